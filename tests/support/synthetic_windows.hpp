#pragma once
// Synthetic episodes for the window-encoder tests (kl, infonce): one context feature (a gain c)
// sets the dynamics s' = s + dt (c a + noise), so an encoder that reads the first k steps can
// identify c; batches carry the windows, positives, bins, weights and one transition each.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <catch2/catch.hpp>

#include "message_of.hpp"

#include "bcpo/batch.hpp"
#include "bcpo/context.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/metrics.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::test::synthetic {

using bcpo::EncoderArgs;
using bcpo::EncoderBatch;
using bcpo::Rng;
using bcpo::WindowBatch;

using bcpo::test::message_of;

inline constexpr int kObs = 2, kAct = 1, kWindow = 10, kBins = 4;
inline constexpr double kActMin = 0.5;

inline bcpo::ContextSpace one_feature() {
  bcpo::ContextFeature f;
  f.name = "gain";
  f.default_value = 1.0;
  f.valid = {0.1, 5.0};
  f.train = {0.5, 2.0};
  f.ood = {0.25, 2.5};
  f.extreme = {0.1, 5.0};
  return bcpo::ContextSpace({f});
}

inline EncoderArgs args_for(int obs = kObs, int act = kAct, std::uint64_t seed = 1) {
  return EncoderArgs{obs, act, one_feature(), seed};
}

// One episode's first k steps under s' = s + dt (c a + noise), a = +-U(0.5, 1), s_0 ~ N(0, 0.5^2).
// Writes the flattened (s, a, s') steps of `length` steps (the rest zero) into column `col`.
struct Episode {
  std::vector<float> steps;  // k * (2 obs + act)
  std::vector<float> mask;
  float s[kObs], a[kAct], s_next[kObs];  // one transition of the episode
};

inline Episode simulate(double c, int length, Rng& rng) {
  const double dt = 0.5;
  const int width = 2 * kObs + kAct;
  Episode e;
  e.steps.assign(static_cast<std::size_t>(kWindow * width), 0.0f);
  e.mask.assign(kWindow, 0.0f);
  double s[kObs];
  for (double& x : s)
    x = 0.5 * rng.normal();
  const int pick = static_cast<int>(rng.below(static_cast<std::uint64_t>(length)));
  for (int t = 0; t < kWindow; ++t) {
    // |a| in [0.5, 1] with a random sign: every step carries the gain.
    const double a = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(kActMin, 1.0);
    double next[kObs];
    for (int i = 0; i < kObs; ++i)
      next[i] = s[i] + dt * (c * a + 0.05 * rng.normal());
    if (t < length) {
      float* step = &e.steps[static_cast<std::size_t>(t * width)];
      for (int i = 0; i < kObs; ++i) {
        step[i] = static_cast<float>(s[i]);
        step[kObs + kAct + i] = static_cast<float>(next[i]);
      }
      step[kObs] = static_cast<float>(a);
      e.mask[static_cast<std::size_t>(t)] = 1.0f;
      if (t == pick) {
        for (int i = 0; i < kObs; ++i) {
          e.s[i] = static_cast<float>(s[i]);
          e.s_next[i] = static_cast<float>(next[i]);
        }
        e.a[0] = static_cast<float>(a);
      }
    }
    for (int i = 0; i < kObs; ++i)
      s[i] = next[i];
  }
  return e;
}

inline double bin_value(int bin) {
  return 0.5 * (bin + 1);  // 0.5, 1, 1.5, 2
}

inline void put(const Episode& e, WindowBatch& w, Eigen::Index col) {
  for (std::size_t i = 0; i < e.steps.size(); ++i)
    w.steps(static_cast<Eigen::Index>(i), col) = e.steps[i];
  for (std::size_t i = 0; i < e.mask.size(); ++i)
    w.mask(static_cast<Eigen::Index>(i), col) = e.mask[i];
}

// A batch of n episodes with random bins; `partial` is the chance of a partial window.
inline EncoderBatch synthetic_batch(int n, Rng& rng, double partial = 0.2) {
  const int width = 2 * kObs + kAct;
  EncoderBatch b;
  for (WindowBatch* w : {&b.windows, &b.positives}) {
    w->steps.setZero(kWindow * width, n);
    w->mask.setZero(kWindow, n);
  }
  b.contexts.resize(1, n);
  b.context_bins.resize(n);
  b.num_bins = kBins;
  b.weights = Eigen::VectorXf::Ones(n);
  b.observations.resize(kObs, n);
  b.actions.resize(kAct, n);
  b.next_observations.resize(kObs, n);
  for (int j = 0; j < n; ++j) {
    const int bin = static_cast<int>(rng.below(kBins));
    const double c = bin_value(bin);
    const auto length = [&] {
      return rng.uniform() < partial ? 3 + static_cast<int>(rng.below(kWindow - 3)) : kWindow;
    };
    const Episode e = simulate(c, length(), rng);
    put(e, b.windows, j);
    put(simulate(c, length(), rng), b.positives, j);
    b.contexts(0, j) = static_cast<float>((c - 1.25) / 0.75);
    b.context_bins[j] = bin;
    for (int i = 0; i < kObs; ++i) {
      b.observations(i, j) = e.s[i];
      b.next_observations(i, j) = e.s_next[i];
    }
    b.actions(0, j) = e.a[0];
  }
  return b;
}

inline double metric(bcpo::MetricsView m, std::string_view name) {
  for (const auto& x : m) {
    if (x.name == name)
      return x.value;
  }
  FAIL("no metric " << name);
  return 0;
}

inline double metric(const bcpo::EncoderUpdate& u, std::string_view name) {
  return metric(u.metrics, name);
}

inline Eigen::MatrixXf encode_mean(bcpo::Encoder& enc, const WindowBatch& w) {
  Eigen::MatrixXf mean, log_std;
  enc.encode(w, Eigen::MatrixXf(), mean, log_std);
  return mean;
}

}  // namespace bcpo::test::synthetic
