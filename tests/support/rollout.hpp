#pragma once
// A fixed-action rollout of any Env and a context with one feature changed, for tests that
// compare trajectories (determinism, the effect of each context feature).
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <catch2/catch.hpp>

#include "bcpo/env.hpp"
#include "message_of.hpp"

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

// The step contract every engine backend keeps (env.hpp), checked on `env` (fresh, not reset)
// and `wild` (made with a reset noise that blows the simulation up): a step before the first
// reset, an action of the wrong size and one with a NaN at `nan_index` are errors naming
// "<backend>/<task>"; the unstable simulation ends with an error naming it and the context, and
// a step after that is refused. Returns the instability message for engine-specific checks.
inline std::string check_step_contract(Env& env, Env& wild, std::size_t nan_index) {
  using Catch::Matchers::Contains;
  const std::string name = env.info().backend + "/" + env.info().task;
  const std::size_t dim = env.info().action_space.dim();
  StepResult r;
  std::vector<float> a(dim, 0.0f);
  CHECK_THAT(message_of<std::exception>([&] { env.step(a, r); }),
             Contains("before the first reset"));
  Eigen::VectorXf obs;
  env.reset(obs);
  CHECK_THAT(message_of<std::exception>([&] { env.step(std::vector<float>(dim - 1, 0.0f), r); }),
             Contains("action has " + std::to_string(dim - 1) + " values"));
  a[nan_index] = std::nanf("");
  CHECK_THAT(message_of<std::exception>([&] { env.step(a, r); }),
             Contains(name + ": action[" + std::to_string(nan_index) + "] is NaN"));

  const std::string wild_name = wild.info().backend + "/" + wild.info().task;
  const std::vector<float> zeros(wild.info().action_space.dim(), 0.0f);
  wild.reset(obs);
  const std::string message = message_of<std::exception>([&] {
    for (int i = 0; i < 20; ++i)
      wild.step(zeros, r);
  });
  CHECK_THAT(message, Contains(wild_name + ": the simulation became unstable"));
  CHECK_THAT(message, Contains("kappa"));
  CHECK_THAT(message_of<std::exception>([&] { wild.step(zeros, r); }),
             Contains("after the episode ended"));
  return message;
}

}  // namespace bcpo::test
