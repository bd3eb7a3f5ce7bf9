#pragma once
// What an observation holds, how the reward is made, when an episode ends and how a reset
// perturbs the state, written once for every physics backend in terms of MuJoCo's generalized
// coordinates (qpos, qvel) of the task's model. A backend only has to produce qpos and qvel in
// that layout (and, for Humanoid, the per-body blocks): then a policy's inputs, its rewards and
// its episode ends mean the same thing whichever engine simulates the task.
#include <cstddef>
#include <span>
#include <string_view>

#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::envs {

// What the reward and the health check saw on one step (for tests and diagnostics).
struct RewardTerms {
  double forward_velocity = 0.0;  // x_velocity = (x_after - x_before) / dt
  double forward_reward = 0.0;
  double healthy_reward = 0.0;
  double ctrl_cost = 0.0;
  bool healthy = true;
};

// qpos layout: CartPole (x, theta); planar walkers (rootx, rootz, rooty, joints...); Ant and
// Humanoid (x, y, z, quaternion w x y z, joints...). qvel: one value per degree of freedom.
//
// Whether the state is healthy: CartPole within its thresholds; a locomotion task by its
// HealthRule (always true for HalfCheetah).
bool is_healthy(const TaskSpec& spec, std::span<const double> qpos, std::span<const double> qvel);

// Writes the generalized-coordinate part of the observation (all of it but Humanoid's per-body
// blocks) to `out` and returns how many values it wrote: CartPole (x, x_dot, theta, theta_dot),
// the planar walkers qpos[1:] and qvel (clipped where the task clips), Ant and Humanoid qpos[2:]
// and qvel.
std::size_t observe_joint_state(const TaskSpec& spec, std::span<const double> qpos,
                                std::span<const double> qvel, float* out);

// Clips the action into the task's bounds, writing it to `clipped`; returns sum(a^2). Throws
// bcpo::Error naming the backend, the task and the index for a NaN.
double clip_action(const TaskSpec& spec, std::string_view backend, std::span<const float> action,
                   std::span<double> clipped);

// The reward terms of one step: `x_before`/`x_after` are the forward positions (ForwardFrom)
// before and after it, `sum_sq` the clipped action's sum of squares, `healthy` the state after it.
RewardTerms reward_terms(const TaskSpec& spec, const TaskParams& params, double x_before,
                         double x_after, double sum_sq, bool healthy);
// The step's reward from its terms (CartPole: +1 per step, the terminating one included).
double step_reward(const TaskSpec& spec, const RewardTerms& terms);
// Whether the step ends the episode as terminated (a terminal state).
bool step_terminates(const TaskSpec& spec, const TaskParams& params, bool healthy);

// A reset: qpos = qpos0 + noise, qvel = noise, with the task's noise kinds and scale drawn from
// `rng` in one fixed order (CartPole: x, x_dot, theta, theta_dot, each U(-s, s); the others every
// qpos, then every qvel), so that one seed gives one initial state on every backend.
void reset_state(const TaskSpec& spec, const TaskParams& params, std::span<const double> qpos0,
                 Rng& rng, std::span<double> qpos, std::span<double> qvel);

}  // namespace bcpo::envs
