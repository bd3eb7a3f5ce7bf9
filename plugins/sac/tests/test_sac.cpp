// Tests of the SAC agent: loading through the registry, its config, acting, the critic target
// (termination vs truncation), Polyak targets, alpha tuning, divergence errors, checkpoints, and
// a small learning sanity check.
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
#include "bcpo/nn/serialize.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/testing.hpp"
#include "sac.hpp"

using bcpo::test::rewrite_without;

namespace {

using bcpo::AgentArgs;
using bcpo::BoxSpace;
using bcpo::ConfigNode;
using bcpo::Rng;
using bcpo::TransitionBatch;
using bcpo::sac::Sac;

using bcpo::test::act;
using bcpo::test::act_det;
using bcpo::test::message_of;
using bcpo::test::metric;
using bcpo::test::number_at;

// Small networks keep the tests fast; `extra` is appended to the YAML section.
const std::string kSmall = "actor_hidden: [32, 32]\ncritic_hidden: [32, 32]\n";

AgentArgs args_for(int obs, int latent, BoxSpace box, std::uint64_t seed = 1) {
  return AgentArgs{obs, latent, std::move(box), seed};
}

// Builds a Sac directly (to reach its networks) from YAML validated against its schema.
Sac make_sac(const AgentArgs& args, const std::string& yaml = kSmall) {
  return bcpo::test::plugin_from_yaml(
      "agent", "sac", bcpo::sac::config_schema(), yaml, [&](const bcpo::ConfigSection& section) {
        return Sac(bcpo::sac::options_from_config(section, args), args);
      });
}

TransitionBatch random_batch(int obs, int latent, int act, int n, Rng& rng) {
  return bcpo::test::random_batch(obs, latent, act, n, rng, 2.0f, 0.2);
}

}  // namespace

TEST_CASE("sac: loads through the registry with its defaults", "[sac]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  ConfigNode n = bcpo::parse_yaml("name: sac\n", "a.yaml");
  const auto agent = reg.make_agent(n, AgentArgs{3, 2, BoxSpace::uniform_bounds(2, -2, 2), 7});
  REQUIRE(agent != nullptr);
  CHECK(agent->update_count() == 0);
  CHECK(number_at(n, "gamma") == Approx(0.99));
  CHECK(number_at(n, "tau") == Approx(0.005));
  CHECK(number_at(n, "alpha") == Approx(0.1));
  CHECK(number_at(n, "lr") == Approx(3e-4));
  for (const char* key : {"actor_hidden", "critic_hidden"}) {
    const ConfigNode* h = n.find(key);
    REQUIRE(h != nullptr);
    REQUIRE(h->is_sequence());
    REQUIRE(h->items().size() == 2);
    CHECK(h->items()[0].text() == "256");
    CHECK(h->items()[1].text() == "256");
  }
  std::vector<float> a(2);
  Rng rng(1);
  agent->act(std::vector<float>{0.1f, 0.2f, 0.3f}, std::vector<float>{0.f, 1.f}, true, rng, a);
  CHECK(std::isfinite(a[0]));
}

TEST_CASE("sac: invalid hyperparameters are config errors naming the key", "[sac]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto fails = [&](const std::string& yaml, const std::string& key) {
    ConfigNode n = bcpo::parse_yaml("name: sac\n" + yaml, "a.yaml");
    const auto msg = message_of<bcpo::ConfigError>([&] {
      (void)reg.make_agent(n, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1});
    });
    CHECK_THAT(msg, Catch::Contains(key) && Catch::Contains("a.yaml:2"));
  };
  fails("lr: 0\n", "lr");
  fails("lr: -1e-3\n", "lr");
  fails("actor_lr: 0\n", "actor_lr");
  fails("tau: 0\n", "tau");
  fails("tau: 1.5\n", "tau");
  fails("gamma: 1.01\n", "gamma");
  fails("alpha: 0\n", "alpha");
  fails("log_std_max: -5\n", "log_std_max");
  fails("log_std_max: -6\n", "log_std_max");
  fails("actor_hidden: [0]\n", "actor_hidden");
  fails("lrr: 1\n", "lr");
  fails("lr_schedule: cosine\n", "lr_schedule");
  fails("lr_final: 0\n", "lr_final");

  // tau = 1 (hard copies) is allowed.
  ConfigNode ok = bcpo::parse_yaml("name: sac\ntau: 1\n" + kSmall, "a.yaml");
  CHECK_NOTHROW(reg.make_agent(ok, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1}));
  // An unbounded action space cannot be squashed.
  ConfigNode plain = bcpo::parse_yaml("name: sac\n" + kSmall, "a.yaml");
  CHECK_THROWS_AS(reg.make_agent(plain, AgentArgs{3, 0, BoxSpace::unbounded(2), 1}), bcpo::Error);
}

TEST_CASE("sac: actions stay inside the action box", "[sac]") {
  BoxSpace box{{-1.f, 0.f, 2.f}, {1.f, 5.f, 3.f}};
  Sac agent = make_sac(args_for(4, 0, box));
  Rng rng(3), obs_rng(4);
  for (int t = 0; t < 200; ++t) {
    // Large observations saturate the tanh, small ones do not.
    const double scale = t % 2 == 0 ? 1.0 : 1e3;
    std::vector<float> obs(4);
    for (auto& x : obs)
      x = static_cast<float>(scale * obs_rng.normal());
    for (bool det : {true, false}) {
      const auto a = act(agent, obs, {}, 3, det, rng);
      CHECK(box.contains(a));
    }
  }
}

TEST_CASE("sac: deterministic acting is reproducible, stochastic follows the Rng", "[sac]") {
  const auto args = args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2), 11);
  Sac a = make_sac(args);
  Sac b = make_sac(args);
  const std::vector<float> s{0.3f, -0.7f, 1.1f}, z{0.5f, -0.5f};
  const auto d1 = act_det(a, s, z, 2);
  CHECK(act_det(a, s, z, 2) == d1);
  CHECK(act_det(b, s, z, 2) == d1);  // same seed, same network
  // The deterministic action ignores the Rng entirely.
  Rng r1(1), r2(2);
  CHECK(act(a, s, z, 2, true, r1) == act(a, s, z, 2, true, r2));

  Rng x1(5), x2(5), y(6);
  const auto s1 = act(a, s, z, 2, false, x1);
  CHECK(act(a, s, z, 2, false, x2) == s1);  // same stream, same sample
  CHECK(act(a, s, z, 2, false, y) != s1);   // another stream, another sample
  CHECK(act(a, s, z, 2, false, x1) != s1);  // the stream advanced
  CHECK(s1 != d1);

  // Another seed gives another network.
  Sac c = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2), 12));
  CHECK(act_det(c, s, z, 2) != d1);
}

TEST_CASE("sac: the actor sees the latent", "[sac]") {
  Sac agent = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  const std::vector<float> s{0.3f, -0.7f, 1.1f};
  CHECK(act_det(agent, s, {0.f, 0.f}, 2) != act_det(agent, s, {1.f, -1.f}, 2));
  // Latent dim 0 (domain randomization) works too.
  Sac dr = make_sac(args_for(3, 0, BoxSpace::uniform_bounds(2, -2, 2)));
  CHECK_NOTHROW(act_det(dr, s, {}, 2));
}

TEST_CASE("sac: wrong sizes throw", "[sac]") {
  Sac agent = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  Rng rng(1);
  std::vector<float> a(2), a3(3);
  const std::vector<float> s{0.f, 0.f, 0.f}, z{0.f, 0.f};
  CHECK_THROWS_AS(agent.act(std::vector<float>{0.f, 0.f}, z, true, rng, a), bcpo::Error);
  CHECK_THROWS_AS(agent.act(s, std::vector<float>{0.f}, true, rng, a), bcpo::Error);
  CHECK_THROWS_AS(agent.act(s, z, false, rng, a3), bcpo::Error);
  CHECK_NOTHROW(agent.act(s, z, false, rng, a));

  Rng data(2);
  TransitionBatch bad = random_batch(3, 1, 2, 8, data);  // latent rows 1, not 2
  CHECK_THROWS_AS(agent.update(bad, rng), bcpo::Error);
  TransitionBatch short_rewards = random_batch(3, 2, 2, 8, data);
  short_rewards.rewards.resize(4);
  CHECK_THROWS_AS(agent.update(short_rewards, rng), bcpo::Error);
  CHECK(agent.update_count() == 0);
}

TEST_CASE("sac: termination stops bootstrapping, truncation does not", "[sac]") {
  // Two states, reward 1 everywhere: s = +1 ends the episode (Q = 1); s = -1 loops onto itself
  // without terminating (Q = 1 / (1 - gamma) = 2 with gamma 0.5). A tiny alpha keeps the entropy
  // term out of the way.
  const auto args = args_for(1, 0, BoxSpace::uniform_bounds(1, -1, 1), 3);
  Sac agent = make_sac(args, kSmall + "gamma: 0.5\ntau: 0.05\nalpha: 1e-4\nlr: 2e-3\n");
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
  bcpo::nn::Matrix<float> input(2, 3), q;
  input << 1.f, 1.f, 1.f, -0.5f, 0.f, 0.5f;
  agent.critic1().infer(input, q);
  for (int j = 0; j < 3; ++j)
    CHECK(q(0, j) == Approx(1.0).margin(0.1));
  input.row(0).setConstant(-1.f);
  agent.critic1().infer(input, q);
  for (int j = 0; j < 3; ++j)
    CHECK(q(0, j) == Approx(2.0).margin(0.1));
}

TEST_CASE("sac: target critics follow by Polyak averaging", "[sac]") {
  const double tau = 0.25;
  Sac agent = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)), kSmall + "tau: 0.25\n");
  // At construction the target is a copy of the critic.
  const auto q_params = agent.critic1().parameters();
  const auto t_params = agent.target_critic1().parameters();
  REQUIRE(q_params.size() == t_params.size());
  for (std::size_t i = 0; i < q_params.size(); ++i)
    CHECK(q_params[i]->value == t_params[i]->value);

  Rng rng(1), data(2);
  const TransitionBatch b = random_batch(3, 2, 2, 16, data);
  for (int step = 0; step < 2; ++step) {
    std::vector<bcpo::nn::Matrix<float>> old_target;
    for (auto* p : t_params)
      old_target.push_back(p->value);
    agent.update(b, rng);
    for (std::size_t i = 0; i < q_params.size(); ++i) {
      const bcpo::nn::Matrix<float> expected = static_cast<float>(1 - tau) * old_target[i] +
                                               static_cast<float>(tau) * q_params[i]->value;
      CHECK((t_params[i]->value - expected).cwiseAbs().maxCoeff() < 1e-6f);
      CHECK(t_params[i]->value != old_target[i]);
      CHECK(t_params[i]->value != q_params[i]->value);
    }
  }
  CHECK(agent.update_count() == 2);
}

TEST_CASE("sac: tuned alpha moves toward the entropy target", "[sac]") {
  const auto args = args_for(3, 0, BoxSpace::uniform_bounds(2, -2, 2));
  Rng data(2);
  const TransitionBatch b = random_batch(3, 0, 2, 16, data);
  {
    // Entropy far above a target of -100: alpha shrinks.
    Sac agent = make_sac(args, kSmall + "tune_alpha: true\ntarget_entropy: -100\nalpha: 0.5\n");
    Rng rng(1);
    double previous = agent.alpha();
    CHECK(previous == Approx(0.5));
    for (int i = 0; i < 3; ++i) {
      const auto m = agent.update(b, rng);
      CHECK(agent.alpha() < previous);
      CHECK(metric(m, "alpha") == Approx(agent.alpha()));
      previous = agent.alpha();
    }
  }
  {
    // Entropy far below a target of +100: alpha grows.
    Sac agent = make_sac(args, kSmall + "tune_alpha: true\ntarget_entropy: 100\nalpha: 0.5\n");
    Rng rng(1);
    agent.update(b, rng);
    CHECK(agent.alpha() > 0.5);
  }
  {
    // Not tuned: alpha stays.
    Sac agent = make_sac(args, kSmall + "alpha: 0.5\n");
    Rng rng(1);
    agent.update(b, rng);
    CHECK(agent.alpha() == Approx(0.5));
  }
}

TEST_CASE("sac: update metrics are finite", "[sac]") {
  Sac agent = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  Rng rng(1), data(2);
  for (int i = 0; i < 5; ++i) {
    const auto m = agent.update(random_batch(3, 2, 2, 16, data), rng);
    for (const char* name : {"critic_loss", "actor_loss", "alpha", "entropy", "q"}) {
      CHECK(std::isfinite(metric(m, name)));
    }
    CHECK(metric(m, "critic_loss") >= 0);
  }
  CHECK(agent.update_count() == 5);
}

TEST_CASE("sac: a NaN reward is an error naming the loss and the update", "[sac]") {
  Sac agent = make_sac(args_for(3, 2, BoxSpace::uniform_bounds(2, -2, 2)));
  Rng rng(1), data(2);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  TransitionBatch b = random_batch(3, 2, 2, 16, data);
  b.rewards[3] = std::numeric_limits<float>::quiet_NaN();
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  const auto before = act_det(agent, s, z, 2);
  const auto msg = message_of<bcpo::Error>([&] { agent.update(b, rng); });
  CHECK_THAT(
      msg, Catch::Contains("critic loss") && Catch::Contains("update 2") && Catch::Contains("sac"));
  CHECK(agent.update_count() == 2);
  CHECK(act_det(agent, s, z, 2) == before);  // no step was taken
}

TEST_CASE("sac: lr_schedule linear lowers the rates to lr_final at the planned updates", "[sac]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  AgentArgs args = args_for(3, 2, box);
  args.planned_updates = 4;
  const std::string yaml =
      kSmall + "lr: 0.01\ncritic_lr: 0.02\nlr_schedule: linear\nlr_final: 0.5\n";
  Sac agent = make_sac(args, yaml);
  Rng rng(1), data(2);
  // Update k (k updates before it) uses 1 - (1 - 0.5) * min(1, k / 4) of the configured rates.
  const std::vector<double> scales{1.0, 0.875, 0.75, 0.625, 0.5, 0.5, 0.5};
  std::stringstream saved;
  for (std::size_t k = 0; k < scales.size(); ++k) {
    INFO("update " << k);
    if (k == 3)
      agent.save(saved);
    agent.update(random_batch(3, 2, 2, 16, data), rng);
    CHECK(agent.actor_optimizer().options().lr == Approx(0.01 * scales[k]));
    CHECK(agent.critic_optimizer().options().lr == Approx(0.02 * scales[k]));
  }
  // A resumed agent goes on where the schedule was.
  Sac resumed = make_sac(args, yaml);
  resumed.load(saved);
  resumed.update(random_batch(3, 2, 2, 16, data), rng);
  CHECK(resumed.actor_optimizer().options().lr == Approx(0.01 * 0.625));

  // constant (the default) keeps the rates.
  Sac constant = make_sac(args, kSmall + "lr: 0.01\n");
  for (int k = 0; k < 6; ++k)
    constant.update(random_batch(3, 2, 2, 16, data), rng);
  CHECK(constant.actor_optimizer().options().lr == 0.01);

  // Without planned updates (a benchmark) a linear schedule is a config error naming the key.
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  ConfigNode n = bcpo::parse_yaml("name: sac\nlr_schedule: linear\n" + kSmall, "a.yaml");
  const auto msg = message_of<bcpo::ConfigError>([&] {
    (void)reg.make_agent(n, AgentArgs{3, 0, BoxSpace::uniform_bounds(2, -2, 2), 1});
  });
  CHECK_THAT(msg, Catch::Contains("a.yaml:2") && Catch::Contains("lr_schedule") &&
                      Catch::Contains("updates the run plans"));
}

TEST_CASE("sac: save and load round trip exactly", "[sac]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Sac a = make_sac(args_for(3, 2, box, 1), kSmall + "tune_alpha: true\n");
  Rng rng(1), data(2);
  for (int i = 0; i < 3; ++i)
    a.update(random_batch(3, 2, 2, 16, data), rng);
  std::stringstream saved;
  a.save(saved);

  Sac b = make_sac(args_for(3, 2, box, 99), kSmall + "tune_alpha: true\n");
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  REQUIRE(act_det(b, s, z, 2) != act_det(a, s, z, 2));
  b.load(saved);
  CHECK(b.update_count() == 3);
  CHECK(act_det(b, s, z, 2) == act_det(a, s, z, 2));
  CHECK(b.alpha() == a.alpha());
  Rng ra(5), rb(5);
  CHECK(act(a, s, z, 2, false, ra) == act(b, s, z, 2, false, rb));

  // The next update is the same (parameters, targets, optimizer moments and steps all restored).
  const TransitionBatch next = random_batch(3, 2, 2, 16, data);
  Rng ua(7), ub(7);
  const auto ma = a.update(next, ua);
  const std::vector<bcpo::Metric> copy_a(ma.begin(), ma.end());
  const auto mb = b.update(next, ub);
  for (std::size_t i = 0; i < copy_a.size(); ++i)
    CHECK(mb[i].value == copy_a[i].value);
  CHECK(act_det(b, s, z, 2) == act_det(a, s, z, 2));
  const auto ta = a.target_critic1().parameters(), tb = b.target_critic1().parameters();
  for (std::size_t i = 0; i < ta.size(); ++i)
    CHECK(ta[i]->value == tb[i]->value);
}

TEST_CASE("sac: a mismatched or damaged state is rejected and changes nothing", "[sac]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Sac agent = make_sac(args_for(3, 2, box, 1));
  Rng rng(1), data(2);
  agent.update(random_batch(3, 2, 2, 16, data), rng);
  const std::vector<float> s{0.1f, 0.2f, 0.3f}, z{0.f, 1.f};
  const auto before = act_det(agent, s, z, 2);

  Sac donor = make_sac(args_for(3, 2, box, 5));
  donor.update(random_batch(3, 2, 2, 16, data), rng);
  donor.update(random_batch(3, 2, 2, 16, data), rng);
  std::stringstream good;
  donor.save(good);
  const std::string bytes = good.str();

  const auto rejected = [&](const std::string& state) {
    std::istringstream in(state);
    CHECK_THROWS_AS(agent.load(in), bcpo::Error);
    CHECK(act_det(agent, s, z, 2) == before);
    CHECK(agent.update_count() == 1);
  };
  // Other dimensions.
  for (const auto& other : {args_for(4, 2, box), args_for(3, 1, box),
                            args_for(3, 2, BoxSpace::uniform_bounds(3, -2, 2))}) {
    Sac o = make_sac(other);
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  // Other hidden sizes.
  {
    Sac o = make_sac(args_for(3, 2, box), "actor_hidden: [16]\ncritic_hidden: [32, 32]\n");
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  // Truncated, corrupted, empty.
  rejected(bytes.substr(0, bytes.size() / 2));
  rejected(bytes.substr(0, bytes.size() - 1));
  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x40);
  rejected(flipped);
  rejected("");
  // Parameters intact but an optimizer record or the update count missing: still nothing loads.
  rejected(rewrite_without(bytes, [](const std::string& n) {
    return n.rfind("critic.adam.v.", 0) == 0 && n.find("q2") != std::string::npos;
  }));
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "alpha.adam.steps"; }));
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "sac.updates"; }));
  rejected(
      rewrite_without(bytes, [](const std::string& n) { return n.rfind("q2_target.", 0) == 0; }));
  // The untouched state still loads.
  std::istringstream in(bytes);
  agent.load(in);
  CHECK(agent.update_count() == 2);
  CHECK(act_det(agent, s, z, 2) == act_det(donor, s, z, 2));
}

TEST_CASE("sac: learns a one-step bandit", "[sac]") {
  // Constant observation, action in [-1, 1], reward -(a - 0.5)^2, every step terminal.
  Sac agent = make_sac(args_for(1, 0, BoxSpace::uniform_bounds(1, -1, 1), 4),
                       "actor_hidden: [64, 64]\ncritic_hidden: [64, 64]\nlr: 1e-3\nalpha: 0.01\n");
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

TEST_CASE("sac: two threads give bit-identical updates to one", "[sac]") {
  // Network and batch sizes where every product goes through the AVX-512 kernel and both threads
  // have real work; max_grad_norm and tuned alpha cover the clipped Adam step and alpha's.
  const std::string yaml =
      "actor_hidden: [64, 64]\ncritic_hidden: [64, 64]\ntune_alpha: true\nmax_grad_norm: 1.0\n";
  const auto box = BoxSpace::uniform_bounds(3, -2, 2);
  AgentArgs one = args_for(5, 2, box, 4), two = one;
  two.threads = 2;
  Sac a = make_sac(one, yaml), b = make_sac(two, yaml);
  Rng ra(11), rb(11), data(3);
  for (int i = 0; i < 40; ++i) {
    const TransitionBatch batch = random_batch(5, 2, 3, 48, data);
    const auto ma = a.update(batch, ra);
    const std::vector<bcpo::Metric> copy_a(ma.begin(), ma.end());
    const auto mb = b.update(batch, rb);
    for (std::size_t m = 0; m < copy_a.size(); ++m)
      REQUIRE(mb[m].value == copy_a[m].value);
  }
  // Everything the agent holds: parameters, targets, Adam moments, alpha, the update count.
  std::stringstream sa, sb;
  a.save(sa);
  b.save(sb);
  CHECK(sa.str() == sb.str());
  CHECK(ra.uniform() == rb.uniform());  // the same draws from the run's Rng
}

TEST_CASE("sac: threads outside 1-2 are refused", "[sac]") {
  AgentArgs args = args_for(3, 0, BoxSpace::uniform_bounds(1, -1, 1));
  args.threads = 3;
  CHECK_THAT(message_of<bcpo::Error>([&] { (void)make_sac(args); }),
             Catch::Matchers::Contains("threads must be 1 or 2"));
}

TEST_CASE("sac: the SDK's round-trip check finds no difference", "[sac]") {
  const auto box = BoxSpace::uniform_bounds(2, -2, 2);
  Sac used = make_sac(args_for(3, 2, box, 1), kSmall + "tune_alpha: true\n");
  Rng rng(1), data(2);
  for (int i = 0; i < 3; ++i)
    used.update(random_batch(3, 2, 2, 16, data), rng);
  Sac fresh = make_sac(args_for(3, 2, box, 99), kSmall + "tune_alpha: true\n");
  const auto problems =
      bcpo::testing::agent_round_trip_problems(used, fresh, random_batch(3, 2, 2, 16, data));
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}
