// The tasks' observations, rewards, health rules and resets on generalized coordinates.
#include "bcpo/envs/task_rules.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::envs {

bool is_healthy(const TaskSpec& spec, std::span<const double> qpos, std::span<const double> qvel) {
  if (spec.cartpole) {
    return std::abs(qpos[0]) <= spec.cartpole->x_threshold &&
           std::abs(qpos[1]) <= spec.cartpole->theta_threshold;
  }
  const HealthRule& h = spec.health;
  if (!h.can_be_unhealthy)
    return true;
  if (h.require_finite) {
    for (double x : qpos) {
      if (!std::isfinite(x))
        return false;
    }
    for (double x : qvel) {
      if (!std::isfinite(x))
        return false;
    }
  }
  // Planar walkers: qpos = (x, z, pitch, ...); free root: (x, y, z, quaternion, ...).
  const bool planar = spec.forward_from == ForwardFrom::root_slide;
  if (!h.within(h.height, qpos[planar ? 1 : 2]))
    return false;
  if (h.angle && !h.within(*h.angle, qpos[2]))
    return false;
  if (h.state) {
    for (std::size_t i = 2; i < qpos.size(); ++i) {
      if (!h.within(*h.state, qpos[i]))
        return false;
    }
    for (double x : qvel) {
      if (!h.within(*h.state, x))
        return false;
    }
  }
  return true;
}

std::size_t observe_joint_state(const TaskSpec& spec, std::span<const double> qpos,
                                std::span<const double> qvel, float* out) {
  float* const start = out;
  if (spec.cartpole) {
    out[0] = static_cast<float>(qpos[0]);
    out[1] = static_cast<float>(qvel[0]);
    out[2] = static_cast<float>(qpos[1]);
    out[3] = static_cast<float>(qvel[1]);
    return 4;
  }
  // Planar walkers drop the x slide; free roots drop x and y.
  const std::size_t skip = spec.forward_from == ForwardFrom::root_slide ? 1 : 2;
  for (std::size_t i = skip; i < qpos.size(); ++i)
    *out++ = static_cast<float>(qpos[i]);
  const double c = spec.velocity_clip;
  for (double v : qvel)
    *out++ = static_cast<float>(std::clamp(v, -c, c));
  return static_cast<std::size_t>(out - start);
}

double clip_action(const TaskSpec& spec, std::string_view backend, std::span<const float> action,
                   std::span<double> clipped) {
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < action.size(); ++i) {
    if (std::isnan(action[i]))
      throw Error(std::string(backend) + "/" + spec.name + ": action[" + std::to_string(i) +
                  "] is NaN");
    const double a = std::clamp(action[i], spec.act_low, spec.act_high);
    clipped[i] = a;
    sum_sq += a * a;
  }
  return sum_sq;
}

RewardTerms reward_terms(const TaskSpec& spec, const TaskParams& params, double x_before,
                         double x_after, double sum_sq, bool healthy) {
  RewardTerms t;
  t.healthy = healthy;
  if (spec.cartpole)
    return t;
  t.forward_velocity = (x_after - x_before) / spec.dt();
  t.forward_reward = params.forward_reward_weight * t.forward_velocity;
  t.healthy_reward = healthy ? params.healthy_reward : 0.0;
  t.ctrl_cost = params.ctrl_cost_weight * sum_sq;
  return t;
}

double step_reward(const TaskSpec& spec, const RewardTerms& t) {
  if (spec.cartpole)
    return spec.alive_bonus;
  return t.forward_reward + t.healthy_reward - t.ctrl_cost;
}

bool step_terminates(const TaskSpec& spec, const TaskParams& params, bool healthy) {
  if (spec.cartpole)
    return !healthy;
  return spec.health.can_be_unhealthy && params.terminate_when_unhealthy && !healthy;
}

void reset_state(const TaskSpec& spec, const TaskParams& params, std::span<const double> qpos0,
                 Rng& rng, std::span<double> qpos, std::span<double> qvel) {
  const double s = params.reset_noise_scale;
  if (spec.cartpole) {
    qpos[0] = qpos0[0] + rng.uniform(-s, s);
    qvel[0] = rng.uniform(-s, s);
    qpos[1] = qpos0[1] + rng.uniform(-s, s);
    qvel[1] = rng.uniform(-s, s);
    return;
  }
  const auto noise = [&](NoiseKind kind) {
    return kind == NoiseKind::uniform ? rng.uniform(-s, s) : s * rng.normal();
  };
  for (std::size_t i = 0; i < qpos.size(); ++i)
    qpos[i] = qpos0[i] + noise(spec.qpos_noise);
  for (std::size_t i = 0; i < qvel.size(); ++i)
    qvel[i] = noise(spec.qvel_noise);
}

}  // namespace bcpo::envs
