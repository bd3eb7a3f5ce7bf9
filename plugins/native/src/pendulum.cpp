// Gymnasium Pendulum-v1, equation for equation; m, l and g come from the context.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "bcpo/error.hpp"
#include "native_tasks.hpp"

namespace bcpo::native {

namespace {

EnvInfo pendulum_info(int max_steps) {
  if (max_steps < 1) {
    throw Error("native/pendulum: max_steps must be >= 1, got " + std::to_string(max_steps));
  }
  EnvInfo info;
  info.backend = "native";
  info.task = "pendulum";
  // (cos theta, sin theta, theta_dot); theta_dot is clipped to the speed limit, so bounded.
  const float speed = static_cast<float>(Pendulum::kMaxSpeed);
  info.observation_space = BoxSpace{{-1.0f, -1.0f, -speed}, {1.0f, 1.0f, speed}};
  info.action_space = BoxSpace::uniform_bounds(1, -static_cast<float>(Pendulum::kMaxTorque),
                                               static_cast<float>(Pendulum::kMaxTorque));
  info.context_space = Pendulum::make_context_space();
  info.dt = Pendulum::kDt;
  info.frame_skip = 1;
  info.max_steps = max_steps;
  return info;
}

}  // namespace

ContextSpace Pendulum::make_context_space() {
  // Order must match the Feature enum.
  return ContextSpace({
      {"m", "kg", "mass of the pendulum", 1.0, {0.05, 20.0}, {0.75, 2.0}, {0.5, 2.5}, {0.1, 5.0}},
      {"l", "m", "length of the pendulum", 1.0, {0.05, 20.0}, {0.75, 2.0}, {0.5, 2.5}, {0.1, 5.0}},
      {"g",
       "m/s^2",
       "gravitational acceleration",
       10.0,
       {0.5, 50.0},
       {7.5, 20.0},
       {5.0, 25.0},
       {1.0, 50.0}},
  });
}

double Pendulum::angle_normalize(double x) {
  // Python's float % takes the sign of the divisor; std::fmod takes the dividend's.
  constexpr double two_pi = 2.0 * std::numbers::pi;
  double r = std::fmod(x + std::numbers::pi, two_pi);
  if (r < 0.0)
    r += two_pi;
  return r - std::numbers::pi;
}

Pendulum::Pendulum(int max_steps) : NativeEnv(pendulum_info(max_steps)) {
  load_context(context());
}

double Pendulum::total_mass() const {
  return context().values[kMass];
}

void Pendulum::load_context(const Context& context) {
  m_ = context.values[kMass];
  l_ = context.values[kLength];
  g_ = context.values[kGravity];
}

void Pendulum::reset_state(Rng& rng) {
  state_.theta = rng.uniform(-std::numbers::pi, std::numbers::pi);
  state_.theta_dot = rng.uniform(-1.0, 1.0);
}

NativeEnv::Outcome Pendulum::advance(double torque) {
  const double th = state_.theta;
  const double thdot = state_.theta_dot;
  // The cost is of the state before the update, as in Gymnasium.
  const double an = angle_normalize(th);
  const double costs = an * an + 0.1 * thdot * thdot + 0.001 * torque * torque;
  double newthdot =
      thdot + (3.0 * g_ / (2.0 * l_) * std::sin(th) + 3.0 / (m_ * l_ * l_) * torque) * kDt;
  newthdot = std::clamp(newthdot, -kMaxSpeed, kMaxSpeed);
  state_.theta = th + newthdot * kDt;
  state_.theta_dot = newthdot;
  return {-costs, false};  // never terminates: only the time limit ends an episode
}

void Pendulum::observe(Eigen::VectorXf& observation) const {
  observation[0] = static_cast<float>(std::cos(state_.theta));
  observation[1] = static_cast<float>(std::sin(state_.theta));
  observation[2] = static_cast<float>(state_.theta_dot);
}

}  // namespace bcpo::native
