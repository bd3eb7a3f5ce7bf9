// The shared task rules on constructed generalized coordinates: health, observation layout,
// action clipping, rewards and resets (each backend's tests check that it feeds them the right
// state).
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "bcpo/envs/task_rules.hpp"
#include "bcpo/error.hpp"

namespace {
using namespace bcpo::envs;
using Catch::Matchers::Contains;
}  // namespace

TEST_CASE("task rules: health of the planar and free-root tasks", "[envs]") {
  const TaskSpec& hopper = task_spec("hopper");
  std::vector<double> qpos{0.3, 1.25, 0.0, 0.0, 0.0, 0.0};
  std::vector<double> qvel(6, 0.0);
  CHECK(is_healthy(hopper, qpos, qvel));
  qpos[1] = 0.69;  // z below 0.7
  CHECK_FALSE(is_healthy(hopper, qpos, qvel));
  qpos[1] = 1.25;
  qpos[2] = 0.21;  // pitch beyond 0.2
  CHECK_FALSE(is_healthy(hopper, qpos, qvel));
  qpos[2] = 0.0;
  qvel[4] = 100.5;  // a velocity beyond 100
  CHECK_FALSE(is_healthy(hopper, qpos, qvel));

  const TaskSpec& ant = task_spec("ant");
  std::vector<double> aq(15, 0.0), av(14, 0.0);
  aq[2] = 1.0;  // inclusive upper bound
  CHECK(is_healthy(ant, aq, av));
  aq[2] = 1.0001;
  CHECK_FALSE(is_healthy(ant, aq, av));
  aq[2] = 0.5;
  av[3] = std::nan("");
  CHECK_FALSE(is_healthy(ant, aq, av));

  const TaskSpec& cheetah = task_spec("halfcheetah");
  std::vector<double> cq(9, 0.0), cv(9, 0.0);
  cq[1] = -5;  // anything goes
  CHECK(is_healthy(cheetah, cq, cv));
  CHECK_FALSE(step_terminates(cheetah, default_params(cheetah), true));

  const TaskSpec& cartpole = task_spec("cartpole");
  CHECK(is_healthy(cartpole, std::vector<double>{2.4, 0.2}, std::vector<double>{0, 0}));
  CHECK_FALSE(is_healthy(cartpole, std::vector<double>{2.41, 0.0}, std::vector<double>{0, 0}));
  CHECK_FALSE(is_healthy(cartpole, std::vector<double>{0.0, 0.21}, std::vector<double>{0, 0}));
}

TEST_CASE("task rules: observation layouts and clipping", "[envs]") {
  const TaskSpec& walker = task_spec("walker2d");
  std::vector<double> qpos(9), qvel(9);
  for (int i = 0; i < 9; ++i) {
    qpos[static_cast<std::size_t>(i)] = i;
    qvel[static_cast<std::size_t>(i)] = 4.0 * i - 12;  // -12 .. 20: clipped to [-10, 10]
  }
  std::vector<float> obs(walker.obs_dim);
  REQUIRE(observe_joint_state(walker, qpos, qvel, obs.data()) == walker.obs_dim);
  CHECK(obs[0] == 1.0f);  // qpos[1:]
  CHECK(obs[7] == 8.0f);
  CHECK(obs[8] == -10.0f);  // clipped
  CHECK(obs[16] == 10.0f);

  const TaskSpec& cartpole = task_spec("cartpole");
  std::vector<float> c(4);
  observe_joint_state(cartpole, std::vector<double>{1, 2}, std::vector<double>{3, 4}, c.data());
  CHECK(c == std::vector<float>{1, 3, 2, 4});  // x, x_dot, theta, theta_dot

  const TaskSpec& humanoid = task_spec("humanoid");
  std::vector<float> h(humanoid.obs_dim);
  CHECK(observe_joint_state(humanoid, std::vector<double>(24, 0.0), std::vector<double>(23, 0.0),
                            h.data()) == 22 + 23);

  std::vector<double> clipped(2);
  CHECK(clip_action(walker, "test", std::vector<float>{2.0f, -0.5f}, clipped) == Approx(1.25));
  CHECK(clipped == std::vector<double>{1.0, -0.5});
  CHECK_THROWS_WITH(clip_action(walker, "test", std::vector<float>{0.0f, std::nanf("")}, clipped),
                    Contains("test/walker2d: action[1] is NaN"));
}

TEST_CASE("task rules: rewards and resets", "[envs]") {
  const TaskSpec& hopper = task_spec("hopper");
  const TaskParams p = default_params(hopper);
  const RewardTerms t = reward_terms(hopper, p, 1.0, 1.0 + 0.5 * hopper.dt(), 2.0, true);
  CHECK(t.forward_velocity == Approx(0.5));
  CHECK(step_reward(hopper, t) == Approx(0.5 + 1.0 - 2e-3));
  const RewardTerms sick = reward_terms(hopper, p, 0.0, 0.0, 0.0, false);
  CHECK(step_reward(hopper, sick) == 0.0);
  CHECK(step_terminates(hopper, p, false));
  TaskParams keep = p;
  keep.terminate_when_unhealthy = false;
  CHECK_FALSE(step_terminates(hopper, keep, false));

  const TaskSpec& cartpole = task_spec("cartpole");
  CHECK(step_reward(cartpole, reward_terms(cartpole, default_params(cartpole), 0, 0, 1, false)) ==
        1.0);

  // The same seed gives the same state, within the noise scale of qpos0.
  const std::vector<double> qpos0{0.0, 1.25, 0.0, 0.0, 0.0, 0.0};
  std::vector<double> q1(6), v1(6), q2(6), v2(6);
  bcpo::Rng a = bcpo::Rng::derive(3, "x"), b = bcpo::Rng::derive(3, "x");
  reset_state(hopper, p, qpos0, a, q1, v1);
  reset_state(hopper, p, qpos0, b, q2, v2);
  CHECK(q1 == q2);
  CHECK(v1 == v2);
  for (std::size_t i = 0; i < 6; ++i) {
    CHECK(std::abs(q1[i] - qpos0[i]) <= hopper.reset_noise_scale);
    CHECK(std::abs(v1[i]) <= hopper.reset_noise_scale);
  }
}
