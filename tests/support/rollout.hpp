#pragma once
// A fixed-action rollout of any Env and a context with one feature changed, for tests that
// compare trajectories (determinism, the effect of each context feature).
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <catch2/catch.hpp>

#include "bcpo/env.hpp"

namespace bcpo::test {

struct Trajectory {
  std::vector<std::vector<float>> observations;
  std::vector<double> rewards;
  bool operator==(const Trajectory&) const = default;
};

// Reset, then a fixed, varied action sequence until done or `steps`.
inline Trajectory rollout(Env& env, int steps) {
  Trajectory t;
  Eigen::VectorXf obs;
  env.reset(obs);
  t.observations.emplace_back(obs.data(), obs.data() + obs.size());
  const auto& space = env.info().action_space;
  std::vector<float> a(space.dim());
  StepResult r;
  for (int i = 0; i < steps; ++i) {
    for (std::size_t j = 0; j < a.size(); ++j)
      a[j] = space.high[j] * static_cast<float>(std::sin(0.7 * i + 1.3 * j));
    env.step(a, r);
    t.observations.emplace_back(r.observation.data(), r.observation.data() + r.observation.size());
    t.rewards.push_back(r.reward);
    if (r.done())
      break;
  }
  return t;
}

// The default context with `feature` set to `value`.
inline Context with_feature(const Env& env, const std::string& feature, double value) {
  Context c = env.info().context_space.defaults();
  c.values[env.info().context_space.index_of(feature)] = value;
  return c;
}

// The default context with `feature` scaled by `factor`.
inline Context scaled_feature(const Env& env, const std::string& feature, double factor) {
  const auto& space = env.info().context_space;
  return with_feature(env, feature, factor * space.defaults().values[space.index_of(feature)]);
}

// Each of the env's context features, scaled by 1.6, changes a seeded fixed-action trajectory,
// and the defaults restore it exactly.
inline void check_features_change_trajectory(Env& env, int steps = 60) {
  env.seed(3);
  const Trajectory base = rollout(env, steps);
  for (const auto& feature : env.info().context_space.features()) {
    INFO(feature.name);
    env.set_context(scaled_feature(env, feature.name, 1.6));
    env.seed(3);
    CHECK_FALSE(rollout(env, steps) == base);
    env.set_context(env.info().context_space.defaults());
    env.seed(3);
    CHECK(rollout(env, steps) == base);
  }
}

// Two envs of one seed give the same trajectory, a second episode of one env repeats it (nothing
// of the last episode carries over), and another seed starts elsewhere.
inline void check_seeding(Env& a, Env& b, int steps = 80) {
  a.seed(11);
  b.seed(11);
  const Trajectory ta = rollout(a, steps);
  CHECK(ta == rollout(b, steps));
  a.seed(11);
  CHECK(rollout(a, steps) == ta);
  b.seed(12);
  CHECK_FALSE(rollout(b, steps).observations.front() == ta.observations.front());
}

}  // namespace bcpo::test
