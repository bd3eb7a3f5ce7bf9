#pragma once
// Rewards, terminations and observations that every CoordinateEnv backend must produce from its
// own state with the shared task rules (the expectations are the same on every engine).
#include <algorithm>
#include <vector>

#include <catch2/catch.hpp>

#include "bcpo/envs/coordinate_env.hpp"

namespace bcpo::test {

// Hopper: a state tilted past the healthy angle terminates with no healthy reward; a known
// action costs 1e-3 sum(a^2) of the clipped action; the observation is qpos[1:], clip(qvel).
inline void check_hopper_rules(envs::CoordinateEnv& env) {
  REQUIRE(env.spec().name == "hopper");
  Eigen::VectorXf obs;
  env.reset(obs);
  std::vector<double> qpos(env.qpos().begin(), env.qpos().end());
  std::vector<double> qvel(env.qvel().size(), 0.0);
  qpos[2] = 0.3;  // tilted beyond the healthy angle
  env.set_state(qpos, qvel);
  CHECK_FALSE(env.healthy());
  StepResult r;
  env.step(std::vector<float>(3, 0.0f), r);
  CHECK(r.terminated);
  CHECK(env.last_reward_terms().healthy_reward == 0.0);

  env.reset(obs);
  env.step(std::vector<float>{1.0f, -2.0f, 0.5f}, r);
  const auto& t = env.last_reward_terms();
  CHECK(t.ctrl_cost == Approx(1e-3 * (1 + 1 + 0.25)));
  CHECK(t.healthy_reward == 1.0);
  CHECK(r.reward == Approx(t.forward_reward + 1.0 - t.ctrl_cost));
  CHECK(r.observation[0] == Approx(env.qpos()[1]));  // qpos[1:]
  CHECK(r.observation[5] == Approx(std::clamp(env.qvel()[0], -10.0, 10.0)));
}

// CartPole: +1 per step, and pushed one way the pole falls within 200 steps (terminated).
inline void check_cartpole_rules(envs::CoordinateEnv& env) {
  REQUIRE(env.spec().name == "cartpole");
  Eigen::VectorXf obs;
  env.reset(obs);
  StepResult r;
  int steps = 0;
  do {
    env.step(std::vector<float>{1.0f}, r);
    ++steps;
    CHECK(r.reward == 1.0);
  } while (!r.done());
  CHECK(r.terminated);
  CHECK(steps < 200);
}

}  // namespace bcpo::test
