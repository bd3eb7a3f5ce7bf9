#pragma once
// Checks of a plugin's save()/load() for its own tests (header-only, installed with the SDK).
//
// A resumed run continues bit for bit only if load() restores everything that act(), encode(),
// sample() and a later update() read; and with train.final_policy: best the trainer save()s a
// plugin during training and load()s it back, so save() must not change it (docs/plugins.md,
// "Randomness" and "save() and load()"). Each function below takes a plugin that has been used
// (trained, observed) and a fresh instance made from the same config, loads the first's bytes
// into the second, drives both through the same calls with the same random streams, and
// returns what differed, in words; an empty list means no difference was found. Both plugins
// are changed by the calls. Use it with any test framework:
//
//   const auto problems = bcpo::testing::agent_round_trip_problems(*trained, *fresh, batch);
//   for (const auto& p : problems) UNSCOPED_INFO(p);   // Catch2
//   CHECK(problems.empty());
//
// The checks compare bits, as the trainer's resume tests do: a difference in the last digit is
// a difference.

#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "bcpo/agent.hpp"
#include "bcpo/batch.hpp"
#include "bcpo/context_sampler.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/metrics.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::testing {

// The bytes a plugin's save() writes.
template <class Plugin>
std::string saved_bytes(const Plugin& plugin) {
  std::ostringstream out(std::ios::binary);
  plugin.save(out);
  return out.str();
}

namespace detail {

inline bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

inline bool same_bits(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 ||
          std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0);
}

inline std::string describe(const std::vector<double>& values) {
  std::string s = "(";
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::ostringstream v;
    v.precision(std::numeric_limits<double>::max_digits10);
    v << values[i];
    s += (i ? ", " : "") + v.str();
  }
  return s + ")";
}

// Metrics of two updates: the same names in the same order, the same bits.
inline void compare_metrics(MetricsView a, MetricsView b, const std::string& what,
                            std::vector<std::string>& problems) {
  if (a.size() != b.size()) {
    problems.push_back(what + ": " + std::to_string(a.size()) + " metrics from the used plugin, " +
                       std::to_string(b.size()) + " from the restored one");
    return;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || !same_bits(a[i].value, b[i].value)) {
      problems.push_back(what + ": metric '" + std::string(a[i].name) +
                         "' = " + describe({a[i].value}) + " from the used plugin, '" +
                         std::string(b[i].name) + "' = " + describe({b[i].value}) +
                         " from the restored one");
    }
  }
}

// save() twice gives the same bytes, and the restored plugin saves them again.
template <class Plugin>
void load_and_compare(const Plugin& used, Plugin& fresh, std::vector<std::string>& problems) {
  const std::string bytes = saved_bytes(used);
  if (saved_bytes(used) != bytes)
    problems.push_back("save() called twice wrote different bytes: save() changes the plugin");
  std::istringstream in(bytes, std::ios::binary);
  fresh.load(in);
  if (saved_bytes(fresh) != bytes) {
    problems.push_back(
        "after load(), save() writes other bytes than were loaded: load() does "
        "not restore everything save() wrote");
  }
}

template <class Plugin>
void compare_after(const Plugin& used, const Plugin& restored, const std::string& after,
                   std::vector<std::string>& problems) {
  if (saved_bytes(used) != saved_bytes(restored)) {
    problems.push_back("after " + after +
                       ", the two save() different bytes: state that save() does not write "
                       "(a counter, optimizer moments, a cached schedule) changed the result");
  }
}

}  // namespace detail

// A context sampler: draws, probabilities at `probes`, then observe() of the drawn contexts
// (with made-up returns) and more draws, on both.
inline std::vector<std::string> sampler_round_trip_problems(ContextSampler& used,
                                                            ContextSampler& fresh,
                                                            const std::vector<Context>& probes,
                                                            std::uint64_t seed = 1,
                                                            int draws = 64) {
  std::vector<std::string> problems;
  detail::load_and_compare(used, fresh, problems);
  for (const Context& c : probes) {
    const double a = used.probability(c), b = fresh.probability(c);
    if (!detail::same_bits(a, b)) {
      problems.push_back("probability" + detail::describe(c.values) + " = " +
                         detail::describe({a}) + " from the used sampler, " +
                         detail::describe({b}) + " from the restored one");
    }
  }
  for (int round = 0; round < 2; ++round) {
    Rng rng_used(seed + static_cast<std::uint64_t>(round)), rng_fresh = rng_used;
    for (int i = 0; i < draws; ++i) {
      const Context a = used.sample(rng_used), b = fresh.sample(rng_fresh);
      if (a != b) {
        problems.push_back(std::string(round == 0 ? "after load()" : "after observe()") +
                           ", draw " + std::to_string(i) + " is " + detail::describe(a.values) +
                           " from the used sampler, " + detail::describe(b.values) +
                           " from the restored one");
        break;
      }
      // Returns that vary with the draw, so that a sampler which learns from them moves.
      const double episode_return = static_cast<double>((i * 37) % 101);
      used.observe(a, episode_return);
      fresh.observe(b, episode_return);
    }
  }
  detail::compare_after(used, fresh, "the same observe() calls", problems);
  return problems;
}

// An agent: act() on every column of the batch (deterministic, then sampled), one update() with
// the same random stream, then act() again, on both.
inline std::vector<std::string> agent_round_trip_problems(Agent& used, Agent& fresh,
                                                          const TransitionBatch& batch,
                                                          std::uint64_t seed = 1) {
  std::vector<std::string> problems;
  detail::load_and_compare(used, fresh, problems);
  if (used.update_count() != fresh.update_count()) {
    problems.push_back("update_count() is " + std::to_string(used.update_count()) +
                       " for the used agent, " + std::to_string(fresh.update_count()) +
                       " for the restored one");
  }
  const Eigen::Index act_dim = batch.actions.rows();
  const auto compare_actions = [&](const std::string& when) {
    for (const bool deterministic : {true, false}) {
      Rng rng_used(seed), rng_fresh(seed);
      Eigen::MatrixXf a(act_dim, batch.size()), b(act_dim, batch.size());
      for (Eigen::Index i = 0; i < batch.size(); ++i) {
        const Eigen::VectorXf obs = batch.observations.col(i);
        const Eigen::VectorXf latent = batch.latents.col(i);
        Eigen::VectorXf out_a(act_dim), out_b(act_dim);
        used.act({obs.data(), static_cast<std::size_t>(obs.size())},
                 {latent.data(), static_cast<std::size_t>(latent.size())}, deterministic, rng_used,
                 {out_a.data(), static_cast<std::size_t>(act_dim)});
        fresh.act({obs.data(), static_cast<std::size_t>(obs.size())},
                  {latent.data(), static_cast<std::size_t>(latent.size())}, deterministic,
                  rng_fresh, {out_b.data(), static_cast<std::size_t>(act_dim)});
        a.col(i) = out_a;
        b.col(i) = out_b;
      }
      if (!detail::same_bits(a, b)) {
        problems.push_back(when + ", " + (deterministic ? "deterministic" : "sampled") +
                           " actions differ between the used and the restored agent");
      }
    }
  };
  compare_actions("after load()");
  Rng rng_used(seed), rng_fresh(seed);
  // The views point into each agent's storage until its next call: compare them now.
  const MetricsView m_used = used.update(batch, rng_used);
  std::vector<Metric> kept(m_used.begin(), m_used.end());
  const MetricsView m_fresh = fresh.update(batch, rng_fresh);
  detail::compare_metrics(kept, m_fresh, "update()", problems);
  detail::compare_after(used, fresh, "the same update()", problems);
  compare_actions("after update()");
  return problems;
}

// An encoder: encode() of the batch's windows, then (for a trainable() one) one update() at
// `beta` with the same random stream and encode() again, on both.
inline std::vector<std::string> encoder_round_trip_problems(Encoder& used, Encoder& fresh,
                                                            const EncoderBatch& batch, double beta,
                                                            std::uint64_t seed = 1) {
  std::vector<std::string> problems;
  detail::load_and_compare(used, fresh, problems);
  const auto compare_codes = [&](const std::string& when) {
    Eigen::MatrixXf mean_a, log_std_a, mean_b, log_std_b;
    used.encode(batch.windows, batch.contexts, mean_a, log_std_a);
    fresh.encode(batch.windows, batch.contexts, mean_b, log_std_b);
    if (!detail::same_bits(mean_a, mean_b) || !detail::same_bits(log_std_a, log_std_b))
      problems.push_back(when + ", encode() gives other z for the used and the restored encoder");
  };
  compare_codes("after load()");
  if (used.trainable()) {
    Rng rng_used(seed), rng_fresh(seed);
    const EncoderUpdate a = used.update(batch, beta, rng_used);
    const std::vector<Metric> kept(a.metrics.begin(), a.metrics.end());
    const EncoderUpdate b = fresh.update(batch, beta, rng_fresh);
    for (const auto& [name, x, y] :
         {std::tuple{"loss", a.loss, b.loss}, std::tuple{"rate", a.rate, b.rate},
          std::tuple{"mi_estimate", a.mi_estimate, b.mi_estimate}}) {
      if (!detail::same_bits(x, y)) {
        problems.push_back(std::string("update(): ") + name + " = " + detail::describe({x}) +
                           " from the used encoder, " + detail::describe({y}) +
                           " from the restored one");
      }
    }
    detail::compare_metrics(kept, b.metrics, "update()", problems);
    detail::compare_after(used, fresh, "the same update()", problems);
    compare_codes("after update()");
  }
  return problems;
}

}  // namespace bcpo::testing
