// Tests of the TD3 agent: loading through the registry, its config, acting, the critic target
// (smoothing noise, termination vs truncation), delayed actor and target updates, Polyak
// averaging, divergence errors, checkpoints, and a small learning sanity check.
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "agent_checks.hpp"
#include "message_of.hpp"

#include "archive_edit.hpp"
#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/testing.hpp"
#include "td3.hpp"

using bcpo::test::rewrite_without;

namespace {

using bcpo::AgentArgs;
using bcpo::BoxSpace;
using bcpo::ConfigNode;
using bcpo::Rng;
using bcpo::TransitionBatch;
using bcpo::td3::Td3;
using MatrixF = bcpo::nn::Matrix<float>;

using bcpo::test::act;
using bcpo::test::act_det;
using bcpo::test::message_of;
using bcpo::test::metric;
using bcpo::test::number_at;

// Small networks keep the tests fast.
const std::string kSmall = "actor_hidden: [32, 32]\ncritic_hidden: [32, 32]\n";

AgentArgs args_for(int obs, int latent, BoxSpace box, std::uint64_t seed = 1) {
  return AgentArgs{obs, latent, std::move(box), seed};
}

// Builds a Td3 directly (to reach its networks) from YAML validated against its schema.
Td3 make_td3(const AgentArgs& args, const std::string& yaml = kSmall) {
  return bcpo::test::plugin_from_yaml(
      "agent", "td3", bcpo::td3::config_schema(), yaml, [&](const bcpo::ConfigSection& section) {
        return Td3(bcpo::td3::options_from_config(section, args), args);
      });
}

TransitionBatch random_batch(int obs, int latent, int act, int n, Rng& rng, float high = 2) {
  return bcpo::test::random_batch(obs, latent, act, n, rng, high, 0.3);
}

std::vector<MatrixF> values(bcpo::nn::Mlp<float>& net) {
  return bcpo::test::parameter_values(net);
}

bool same(bcpo::nn::Mlp<float>& net, const std::vector<MatrixF>& v) {
  return bcpo::test::same_values(net, v);
}

// target == (1 - tau) old_target + tau source, parameter by parameter.
void check_polyak(bcpo::nn::Mlp<float>& target, const std::vector<MatrixF>& old_target,
                  bcpo::nn::Mlp<float>& source, double tau) {
  const auto t = target.parameters(), s = source.parameters();
  REQUIRE(t.size() == s.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const MatrixF expected =
        static_cast<float>(1 - tau) * old_target[i] + static_cast<float>(tau) * s[i]->value;
    CHECK((t[i]->value - expected).cwiseAbs().maxCoeff() < 1e-6f);
    CHECK(t[i]->value != old_target[i]);
  }
}

// The critic loss of one update computed directly from the networks, replaying the agent's draws
// of the target smoothing noise from a copy of its Rng.
double expected_critic_loss(Td3& agent, const TransitionBatch& b, Rng rng, float half_range) {
  const auto& o = agent.options();
  const Eigen::Index n = b.size(), d = b.actions.rows();
  MatrixF s(b.observations.rows() + b.latents.rows(), n), s2(s.rows(), n);
  s << b.observations, b.latents;
  s2 << b.next_observations, b.latents;
  MatrixF a2, noise, q1n, q2n, q1, q2;
  agent.target_actor().infer(s2, a2);
  bcpo::nn::standard_normal(rng, d, n, noise);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < d; ++i) {
      const float eps =
          std::clamp(static_cast<float>(o.policy_noise) * noise(i, j),
                     -static_cast<float>(o.noise_clip), static_cast<float>(o.noise_clip));
      a2(i, j) = std::clamp(a2(i, j) + eps, -1.f, 1.f);
    }
  }
  MatrixF in2(s2.rows() + d, n), in(s.rows() + d, n);
  in2 << s2, a2;
  in << s, b.actions / half_range;
  agent.target_critic1().infer(in2, q1n);
  agent.target_critic2().infer(in2, q2n);
  agent.critic1().infer(in, q1);
  agent.critic2().infer(in, q2);
  double loss = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double y =
        b.rewards[j] + o.gamma * (1.0 - b.terminated[j]) * std::min<double>(q1n(0, j), q2n(0, j));
    loss += ((q1(0, j) - y) * (q1(0, j) - y) + (q2(0, j) - y) * (q2(0, j) - y)) /
            static_cast<double>(n);
  }
  return loss;
}

}  // namespace

TEST_CASE("td3: loads through the registry with its defaults", "[td3]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto* record = reg.try_find(bcpo::PluginKind::agent, "td3");
  REQUIRE(record != nullptr);
  CHECK(record->entry.version == "1.0.0");
  ConfigNode n = bcpo::parse_yaml("name: td3\n", "a.yaml");
  const auto agent = reg.make_agent(n, AgentArgs{3, 2, BoxSpace::uniform_bounds(2, -2, 2), 7});
  REQUIRE(agent != nullptr);
  CHECK(agent->update_count() == 0);
  CHECK(number_at(n, "gamma") == Approx(0.99));
  CHECK(number_at(n, "tau") == Approx(0.005));
  CHECK(number_at(n, "lr") == Approx(3e-4));
  CHECK(number_at(n, "policy_delay") == 2);
  CHECK(number_at(n, "policy_noise") == Approx(0.2));
  CHECK(number_at(n, "noise_clip") == Approx(0.5));
  CHECK(number_at(n, "exploration_noise") == Approx(0.1));
  CHECK(number_at(n, "max_grad_norm") == 0);
  for (const char* key : {"actor_hidden", "critic_hidden"}) {
    const ConfigNode* h = n.find(key);
    REQUIRE(h != nullptr);
    REQUIRE(h->is_sequence());
    REQUIRE(h->items().size() == 2);
    CHECK(h->items()[0].text() == "256");
    CHECK(h->items()[1].text() == "256");
  }
  Rng rng(1), data(2);
  std::vector<float> a(2);
  agent->act(std::vector<float>{0.1f, 0.2f, 0.3f}, std::vector<float>{0.f, 1.f}, true, rng, a);
  CHECK(std::isfinite(a[0]));
  agent->update(random_batch(3, 2, 2, 8, data), rng);
  CHECK(agent->update_count() == 1);
}

TEST_CASE("td3: invalid hyperparameters are config errors naming the key", "[td3]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto fails = [&](const std::string& yaml, const std::string& key) {
    ConfigNode n = bcpo::parse_yaml("name: td3\n" + yaml, "a.yaml");
    const auto msg = message_of<bcpo::ConfigError>([&] {
      (void)reg.make_agent(n, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1});
    });
    CHECK_THAT(msg, Catch::Contains(key) && Catch::Contains("a.yaml:2"));
  };
  fails("lr: 0\n", "lr");
  fails("critic_lr: -1\n", "critic_lr");
  fails("tau: 0\n", "tau");
  fails("tau: 1.5\n", "tau");
  fails("gamma: 0\n", "gamma");
  fails("policy_delay: 0\n", "policy_delay");
  fails("policy_delay: 1.5\n", "policy_delay");
  fails("policy_noise: -0.1\n", "policy_noise");
  fails("noise_clip: -1\n", "noise_clip");
  fails("exploration_noise: -0.1\n", "exploration_noise");
  fails("max_grad_norm: -1\n", "max_grad_norm");
  fails("critic_activation: sigmoid\n", "critic_activation");
  fails("policy_dleay: 3\n", "policy_delay");
  fails("lr_schedule: step\n", "lr_schedule");

  ConfigNode ok = bcpo::parse_yaml(
      "name: td3\ntau: 1\npolicy_delay: 1\npolicy_noise: 0\nexploration_noise: 0\n" + kSmall,
      "a.yaml");
  CHECK_NOTHROW(reg.make_agent(ok, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1}));
  ConfigNode plain = bcpo::parse_yaml("name: td3\n" + kSmall, "a.yaml");
  CHECK_THROWS_AS(reg.make_agent(plain, AgentArgs{3, 0, BoxSpace::unbounded(2), 1}), bcpo::Error);
}

TEST_CASE("td3: actions stay inside the action box", "[td3]") {
  BoxSpace box{{-1.f, 0.f, 2.f}, {1.f, 5.f, 3.f}};
  // Large exploration noise pushes samples against the bounds.
  Td3 agent = make_td3(args_for(4, 0, box), kSmall + "exploration_noise: 3\n");
  Rng rng(3), obs_rng(4);
  int at_bound = 0;
  for (int t = 0; t < 200; ++t) {
    const double scale = t % 2 == 0 ? 1.0 : 1e3;
    std::vector<float> obs(4);
    for (auto& x : obs)
      x = static_cast<float>(scale * obs_rng.normal());
    for (bool det : {true, false}) {
      const auto a = act(agent, obs, {}, 3, det, rng);
      CHECK(box.contains(a));
      if (!det && (a[0] == -1.f || a[0] == 1.f))
        ++at_bound;
    }
  }
  CHECK(at_bound > 0);  // the noisy action was clipped, not wrapped or rejected
}

TEST_CASE("td3: deterministic acting is reproducible, exploration follows the Rng", "[td3]") {
  const auto args = args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2), 11);
  Td3 a = make_td3(args);
  Td3 b = make_td3(args);
  const std::vector<float> s{0.3f, -0.7f, 1.1f}, z{0.5f, -0.5f};
  const auto d1 = act_det(a, s, z, 2);
  CHECK(act_det(a, s, z, 2) == d1);
  CHECK(act_det(b, s, z, 2) == d1);
  Rng r1(1), r2(2);
  CHECK(act(a, s, z, 2, true, r1) == act(a, s, z, 2, true, r2));

  Rng x1(5), x2(5), y(6);
  const auto s1 = act(a, s, z, 2, false, x1);
  CHECK(act(a, s, z, 2, false, x2) == s1);
  CHECK(act(a, s, z, 2, false, y) != s1);
  CHECK(act(a, s, z, 2, false, x1) != s1);
  CHECK(s1 != d1);

  // The noise is N(0, exploration_noise) in the unit box: half-range 2 scales it to 2 * 0.1.
  Rng noise(8);
  double sum = 0, sum_sq = 0;
  const int draws = 2000;
  for (int i = 0; i < draws; ++i) {
    const auto x = act(a, s, z, 2, false, noise);
    const double dev = (x[0] - d1[0]) / 2.0;
    sum += dev;
    sum_sq += dev * dev;
  }
  const double mean = sum / draws, stddev = std::sqrt(sum_sq / draws - mean * mean);
  if (std::abs(d1[0]) < 1.5f) {  // away from the bounds the clip does not matter
    CHECK(mean == Approx(0.0).margin(0.01));
    CHECK(stddev == Approx(0.1).epsilon(0.1));
  }

  // Zero exploration noise: the noisy action is the deterministic one.
  Td3 quiet = make_td3(args, kSmall + "exploration_noise: 0\n");
  Rng q(3);
  CHECK(act(quiet, s, z, 2, false, q) == act_det(quiet, s, z, 2));

  Td3 c = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2), 12));
  CHECK(act_det(c, s, z, 2) != d1);
}

TEST_CASE("td3: the actor sees the latent, and wrong sizes throw", "[td3]") {
  Td3 agent = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  const std::vector<float> s{0.3f, -0.7f, 1.1f}, z{0.f, 0.f};
  CHECK(act_det(agent, s, z, 2) != act_det(agent, s, {1.f, -1.f}, 2));
  Td3 dr = make_td3(args_for(3, 0, BoxSpace::uniform_bounds(2, -2, 2)));
  CHECK_NOTHROW(act_det(dr, s, {}, 2));

  Rng rng(1);
  std::vector<float> a(2), a3(3);
  CHECK_THROWS_AS(agent.act(std::vector<float>{0.f, 0.f}, z, true, rng, a), bcpo::Error);
  CHECK_THROWS_AS(agent.act(s, std::vector<float>{0.f}, true, rng, a), bcpo::Error);
  CHECK_THROWS_AS(agent.act(s, z, false, rng, a3), bcpo::Error);

  Rng data(2);
  CHECK_THROWS_AS(agent.update(random_batch(3, 1, 2, 8, data), rng), bcpo::Error);
  TransitionBatch short_terminated = random_batch(3, 2, 2, 8, data);
  short_terminated.terminated.resize(4);
  CHECK_THROWS_AS(agent.update(short_terminated, rng), bcpo::Error);
  TransitionBatch bad_next = random_batch(3, 2, 2, 8, data);
  bad_next.next_observations.resize(2, 8);
  CHECK_THROWS_AS(agent.update(bad_next, rng), bcpo::Error);
  CHECK(agent.update_count() == 0);
}

TEST_CASE("td3: the critic target matches a direct computation", "[td3]") {
  // Large smoothing noise with a tight clip exercises both clips.
  Td3 agent = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)),
                       kSmall + "gamma: 0.9\npolicy_noise: 1.0\nnoise_clip: 0.3\n");
  Rng rng(1), data(2);
  for (int i = 0; i < 3; ++i)
    agent.update(random_batch(3, 2, 2, 16, data), rng);
  TransitionBatch b = random_batch(3, 2, 2, 16, data);
  const double expected = expected_critic_loss(agent, b, rng, 2.0f);
  Rng copy = rng;
  const auto m = agent.update(b, copy);
  CHECK(metric(m, "critic_loss") == Approx(expected).epsilon(1e-4));

  // The same check would fail if terminated were ignored: flipping it changes the loss.
  TransitionBatch flipped = b;
  flipped.terminated = Eigen::VectorXf::Ones(b.size()) - b.terminated;
  CHECK(expected_critic_loss(agent, flipped, rng, 2.0f) !=
        Approx(expected_critic_loss(agent, b, rng, 2.0f)).epsilon(1e-3));
}

TEST_CASE("td3: termination stops bootstrapping, truncation does not", "[td3]") {
  // Reward 1 everywhere: s = +1 terminates (Q = 1); s = -1 loops onto itself without terminating
  // (Q = 1 / (1 - gamma) = 2 with gamma 0.5).
  Td3 agent = make_td3(args_for(1, 0, BoxSpace::uniform_bounds(1, -1, 1), 3),
                       kSmall + "gamma: 0.5\ntau: 0.1\nlr: 2e-3\n");
  const int n = 32;
  Rng rng(9), data(10);
  TransitionBatch b;
  b.observations.resize(1, n);
  b.actions.resize(1, n);
  b.rewards = Eigen::VectorXf::Ones(n);
  b.terminated.resize(n);
  b.latents.resize(0, n);
  for (int j = 0; j < n; ++j) {
    const bool terminal = j % 2 == 0;
    b.observations(0, j) = terminal ? 1.f : -1.f;
    b.terminated[j] = terminal ? 1.f : 0.f;
  }
  b.next_observations = b.observations;
  for (int t = 0; t < 600; ++t) {
    for (int j = 0; j < n; ++j)
      b.actions(0, j) = static_cast<float>(data.uniform(-1, 1));
    agent.update(b, rng);
  }
  MatrixF input(2, 3), q;
  input << 1.f, 1.f, 1.f, -0.5f, 0.f, 0.5f;
  agent.critic1().infer(input, q);
  for (int j = 0; j < 3; ++j)
    CHECK(q(0, j) == Approx(1.0).margin(0.1));
  input.row(0).setConstant(-1.f);
  agent.critic1().infer(input, q);
  for (int j = 0; j < 3; ++j)
    CHECK(q(0, j) == Approx(2.0).margin(0.1));
}

TEST_CASE("td3: the actor and the targets move only every policy_delay updates", "[td3]") {
  const double tau = 0.25;
  Td3 agent = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)),
                       kSmall + "tau: 0.25\npolicy_delay: 2\n");
  // At construction every target is a copy.
  CHECK(same(agent.target_actor(), values(agent.actor())));
  CHECK(same(agent.target_critic1(), values(agent.critic1())));
  CHECK(same(agent.target_critic2(), values(agent.critic2())));

  Rng rng(1), data(2);
  const TransitionBatch b = random_batch(3, 2, 2, 16, data);
  for (int round = 0; round < 2; ++round) {
    const auto actor0 = values(agent.actor()), q1_0 = values(agent.critic1());
    const auto ta0 = values(agent.target_actor()), t1_0 = values(agent.target_critic1()),
               t2_0 = values(agent.target_critic2());
    // Odd update: critics only.
    const auto m1 = agent.update(b, rng);
    CHECK_FALSE(same(agent.critic1(), q1_0));
    CHECK(same(agent.actor(), actor0));
    CHECK(same(agent.target_actor(), ta0));
    CHECK(same(agent.target_critic1(), t1_0));
    CHECK(same(agent.target_critic2(), t2_0));
    if (round == 0)
      CHECK(metric(m1, "actor_loss") == 0);  // not computed yet
    // Even update: actor, then Polyak on every target.
    const auto m2 = agent.update(b, rng);
    CHECK_FALSE(same(agent.actor(), actor0));
    check_polyak(agent.target_actor(), ta0, agent.actor(), tau);
    check_polyak(agent.target_critic1(), t1_0, agent.critic1(), tau);
    check_polyak(agent.target_critic2(), t2_0, agent.critic2(), tau);
    CHECK(metric(m2, "actor_loss") != 0);
    CHECK(std::isfinite(metric(m2, "actor_loss")));
  }
  CHECK(agent.update_count() == 4);

  // policy_delay 1: every update moves the actor and the targets.
  Td3 every =
      make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)), kSmall + "policy_delay: 1\n");
  const auto a0 = values(every.actor()), t0 = values(every.target_critic1());
  every.update(b, rng);
  CHECK_FALSE(same(every.actor(), a0));
  CHECK_FALSE(same(every.target_critic1(), t0));
}

TEST_CASE("td3: the actor ascends Q1", "[td3]") {
  // The actor's step increases Q1(s, pi(s)) on the batch (a small lr keeps it first order).
  Td3 agent = make_td3(args_for(3, 0, BoxSpace::uniform_bounds(2, -1, 1)),
                       kSmall + "policy_delay: 1\ncritic_lr: 1e-12\nactor_lr: 1e-3\n");
  Rng rng(1), data(2);
  const TransitionBatch b = random_batch(3, 0, 2, 64, data, 1);
  const auto q_of_pi = [&] {
    MatrixF pi, in(5, b.size()), q;
    agent.actor().infer(b.observations, pi);
    in << b.observations, pi;
    agent.critic1().infer(in, q);
    return static_cast<double>(q.mean());
  };
  const double before = q_of_pi();
  const auto m = agent.update(b, rng);
  CHECK(metric(m, "actor_loss") == Approx(-before).epsilon(1e-3));
  CHECK(q_of_pi() > before);
}

TEST_CASE("td3: update metrics are finite", "[td3]") {
  Td3 agent = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  Rng rng(1), data(2);
  for (int i = 0; i < 5; ++i) {
    const auto m = agent.update(random_batch(3, 2, 2, 16, data), rng);
    REQUIRE(m.size() == 3);
    for (const char* name : {"critic_loss", "actor_loss", "q"})
      CHECK(std::isfinite(metric(m, name)));
    CHECK(metric(m, "critic_loss") >= 0);
  }
}

TEST_CASE("td3: a NaN reward is an error naming the loss and the update", "[td3]") {
  Td3 agent = make_td3(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  Rng rng(1), data(2);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  TransitionBatch b = random_batch(3, 2, 2, 16, data);
  b.rewards[5] = std::numeric_limits<float>::quiet_NaN();
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  const auto before = act_det(agent, s, z, 2);
  const auto q1 = values(agent.critic1());
  const auto msg = message_of<bcpo::Error>([&] { agent.update(b, rng); });
  CHECK_THAT(
      msg, Catch::Contains("critic loss") && Catch::Contains("update 3") && Catch::Contains("td3"));
  CHECK(agent.update_count() == 3);
  CHECK(act_det(agent, s, z, 2) == before);
  CHECK(same(agent.critic1(), q1));

  TransitionBatch inf_obs = random_batch(3, 2, 2, 16, data);
  inf_obs.observations(0, 0) = std::numeric_limits<float>::infinity();
  CHECK_THROWS_AS(agent.update(inf_obs, rng), bcpo::Error);
}

TEST_CASE("td3: lr_schedule linear lowers the rates to lr_final at the planned updates", "[td3]") {
  AgentArgs args = args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2));
  args.planned_updates = 4;
  Td3 agent =
      make_td3(args, kSmall + "lr: 0.01\ncritic_lr: 0.02\nlr_schedule: linear\nlr_final: 0.5\n");
  Rng rng(1), data(2);
  // Update k (k updates before it) uses 1 - (1 - 0.5) * min(1, k / 4) of the configured rates.
  const std::vector<double> scales{1.0, 0.875, 0.75, 0.625, 0.5, 0.5};
  for (std::size_t k = 0; k < scales.size(); ++k) {
    INFO("update " << k);
    agent.update(random_batch(3, 2, 2, 16, data), rng);
    CHECK(agent.actor_optimizer().options().lr == Approx(0.01 * scales[k]));
    CHECK(agent.critic_optimizer().options().lr == Approx(0.02 * scales[k]));
  }
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  ConfigNode n = bcpo::parse_yaml("name: td3\nlr_schedule: linear\n" + kSmall, "a.yaml");
  const auto msg = message_of<bcpo::ConfigError>([&] {
    (void)reg.make_agent(n, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1});
  });
  CHECK_THAT(msg, Catch::Contains("a.yaml:2") && Catch::Contains("lr_schedule"));
}

TEST_CASE("td3: save and load round trip exactly", "[td3]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Td3 a = make_td3(args_for(3, 2, box, 1));
  Rng rng(1), data(2);
  for (int i = 0; i < 3; ++i)
    a.update(random_batch(3, 2, 2, 16, data), rng);  // odd: mid-delay
  std::stringstream saved;
  a.save(saved);

  Td3 b = make_td3(args_for(3, 2, box, 99));
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  REQUIRE(act_det(b, s, z, 2) != act_det(a, s, z, 2));
  b.load(saved);
  CHECK(b.update_count() == 3);
  CHECK(act_det(b, s, z, 2) == act_det(a, s, z, 2));
  Rng ra(5), rb(5);
  CHECK(act(a, s, z, 2, false, ra) == act(b, s, z, 2, false, rb));

  // The next update (an actor step: the phase of the delay is restored too) is identical.
  const TransitionBatch next = random_batch(3, 2, 2, 16, data);
  Rng ua(7), ub(7);
  const auto ma = a.update(next, ua);
  const std::vector<bcpo::Metric> copy_a(ma.begin(), ma.end());
  const auto mb = b.update(next, ub);
  for (std::size_t i = 0; i < copy_a.size(); ++i)
    CHECK(mb[i].value == copy_a[i].value);
  CHECK(act_det(b, s, z, 2) == act_det(a, s, z, 2));
  CHECK(same(b.target_actor(), values(a.target_actor())));
  CHECK(same(b.target_critic2(), values(a.target_critic2())));
}

TEST_CASE("td3: a mismatched or damaged state is rejected and changes nothing", "[td3]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Td3 agent = make_td3(args_for(3, 2, box, 1));
  Rng rng(1), data(2);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  const auto before = act_det(agent, s, z, 2);
  const auto q1 = values(agent.critic1());

  Td3 donor = make_td3(args_for(3, 2, box, 5));
  for (int i = 0; i < 4; ++i)
    donor.update(random_batch(3, 2, 2, 16, data), rng);
  std::stringstream good;
  donor.save(good);
  const std::string bytes = good.str();

  const auto rejected = [&](const std::string& state) {
    std::istringstream in(state);
    CHECK_THROWS_AS(agent.load(in), bcpo::Error);
    CHECK(act_det(agent, s, z, 2) == before);
    CHECK(same(agent.critic1(), q1));
    CHECK(agent.update_count() == 1);
  };
  for (const auto& other : {args_for(4, 2, box), args_for(3, 1, box),
                            args_for(3, 2, BoxSpace::uniform_bounds(3, -2, 2))}) {
    Td3 o = make_td3(other);
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  {
    Td3 o = make_td3(args_for(3, 2, box), "actor_hidden: [32, 32]\ncritic_hidden: [16]\n");
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  rejected(bytes.substr(0, bytes.size() / 2));
  rejected(bytes.substr(0, bytes.size() - 1));
  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x40);
  rejected(flipped);
  rejected("");
  rejected(rewrite_without(bytes, [](const std::string& n) {
    return n.rfind("critic.adam.m.", 0) == 0 && n.find("q2") != std::string::npos;
  }));
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "actor.adam.steps"; }));
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "td3.updates"; }));
  rejected(rewrite_without(bytes,
                           [](const std::string& n) { return n.rfind("actor_target.", 0) == 0; }));
  // A SAC-shaped or foreign archive is rejected too.
  {
    bcpo::nn::ArchiveWriter w;
    w.add_integer("sac.observation_dim", 3);
    std::ostringstream out;
    w.write(out);
    rejected(out.str());
  }
  std::istringstream in(bytes);
  agent.load(in);
  CHECK(agent.update_count() == 4);
  CHECK(act_det(agent, s, z, 2) == act_det(donor, s, z, 2));
}

TEST_CASE("td3: learns a one-step bandit", "[td3]") {
  // Constant observation, action in [-1, 1], reward -(a - 0.5)^2, every step terminal.
  Td3 agent = make_td3(args_for(1, 0, BoxSpace::uniform_bounds(1, -1, 1), 4),
                       "actor_hidden: [64, 64]\ncritic_hidden: [64, 64]\nlr: 1e-3\n");
  const int n = 64;
  Rng rng(1), data(2);
  TransitionBatch b;
  b.observations = Eigen::MatrixXf::Ones(1, n);
  b.next_observations = b.observations;
  b.actions.resize(1, n);
  b.rewards.resize(n);
  b.terminated = Eigen::VectorXf::Ones(n);
  b.latents.resize(0, n);
  // 1000 updates: across seeds the action lands within 0.06 of 0.5 (0.14 at 400 for TD3).
  for (int t = 0; t < 1000; ++t) {
    for (int j = 0; j < n; ++j) {
      const float a = static_cast<float>(data.uniform(-1, 1));
      b.actions(0, j) = a;
      b.rewards[j] = -(a - 0.5f) * (a - 0.5f);
    }
    agent.update(b, rng);
  }
  const auto a = act_det(agent, {1.f}, {}, 1);
  CHECK(a[0] == Approx(0.5).margin(0.1));
}

TEST_CASE("td3: two threads give bit-identical updates to one", "[td3]") {
  // Sizes where every product goes through the AVX-512 kernel; 41 updates cover actor steps
  // and the critic-only updates between them; max_grad_norm covers the clipped Adam step.
  const std::string yaml = "actor_hidden: [64, 64]\ncritic_hidden: [64, 64]\nmax_grad_norm: 1.0\n";
  const auto box = BoxSpace::uniform_bounds(3, -2, 2);
  AgentArgs one = args_for(5, 2, box, 4), two = one;
  two.threads = 2;
  Td3 a = make_td3(one, yaml), b = make_td3(two, yaml);
  Rng ra(11), rb(11), data(3);
  for (int i = 0; i < 41; ++i) {
    const TransitionBatch batch = random_batch(5, 2, 3, 48, data);
    const auto ma = a.update(batch, ra);
    const std::vector<bcpo::Metric> copy_a(ma.begin(), ma.end());
    const auto mb = b.update(batch, rb);
    for (std::size_t m = 0; m < copy_a.size(); ++m)
      REQUIRE(mb[m].value == copy_a[m].value);
  }
  std::stringstream sa, sb;
  a.save(sa);
  b.save(sb);
  CHECK(sa.str() == sb.str());
  CHECK(ra.uniform() == rb.uniform());
}

TEST_CASE("td3: the SDK's round-trip check finds no difference", "[td3]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Td3 used = make_td3(args_for(3, 2, box, 1));
  Rng rng(1), data(2);
  for (int i = 0; i < 3; ++i)
    used.update(random_batch(3, 2, 2, 16, data), rng);  // odd: mid-delay
  Td3 fresh = make_td3(args_for(3, 2, box, 99));
  const auto problems =
      bcpo::testing::agent_round_trip_problems(used, fresh, random_batch(3, 2, 2, 16, data));
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}
