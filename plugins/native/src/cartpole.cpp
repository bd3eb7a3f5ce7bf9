// Gymnasium's classic CartPole equations (Euler integration) with a continuous force; the pole
// mass, pole half-length and cart mass come from the context.
#include <cmath>
#include <string>
#include <utility>

#include "bcpo/error.hpp"
#include "native_tasks.hpp"

namespace bcpo::native {

namespace {

// A feature whose ranges are fixed multiples of its default.
ContextFeature scaled_feature(std::string name, std::string unit, std::string description,
                              double d) {
  return {std::move(name),    std::move(unit),     std::move(description), d,
          {0.05 * d, 10 * d}, {0.75 * d, 2.0 * d}, {0.5 * d, 2.5 * d},     {0.1 * d, 5.0 * d}};
}

EnvInfo cartpole_info(int max_steps) {
  if (max_steps < 1) {
    throw Error("native/cartpole: max_steps must be >= 1, got " + std::to_string(max_steps));
  }
  EnvInfo info;
  info.backend = "native";
  info.task = "cartpole";
  // (x, x_dot, theta, theta_dot). Declared unbounded: the last observation of an episode lies
  // past the termination thresholds, by far under light, short poles, so no bound would hold.
  info.observation_space = BoxSpace::unbounded(4);
  info.action_space = BoxSpace::uniform_bounds(1, -1.0f, 1.0f);
  info.context_space = CartPole::make_context_space();
  info.dt = CartPole::kTau;
  info.frame_skip = 1;
  info.max_steps = max_steps;
  return info;
}

}  // namespace

ContextSpace CartPole::make_context_space() {
  return ContextSpace({
      scaled_feature("pole_mass", "kg", "mass of the pole", 0.1),
      scaled_feature("pole_length", "m", "half the length of the pole (Gymnasium's length)", 0.5),
      scaled_feature("cart_mass", "kg", "mass of the cart", 1.0),
  });
}

CartPole::CartPole(int max_steps) : NativeEnv(cartpole_info(max_steps)) {
  load_context(context());
}

double CartPole::total_mass() const {
  const Context& c = context();
  return c.values[kCartMass] + c.values[kPoleMass];
}

void CartPole::load_context(const Context& context) {
  pole_mass_ = context.values[kPoleMass];
  pole_length_ = context.values[kPoleLength];
  cart_mass_ = context.values[kCartMass];
}

void CartPole::reset_state(Rng& rng) {
  state_.x = rng.uniform(-0.05, 0.05);
  state_.x_dot = rng.uniform(-0.05, 0.05);
  state_.theta = rng.uniform(-0.05, 0.05);
  state_.theta_dot = rng.uniform(-0.05, 0.05);
}

NativeEnv::Outcome CartPole::advance(double action) {
  const double force = kForceMag * action;
  const double total_mass = cart_mass_ + pole_mass_;
  const double polemass_length = pole_mass_ * pole_length_;
  const double costheta = std::cos(state_.theta);
  const double sintheta = std::sin(state_.theta);
  const double temp =
      (force + polemass_length * state_.theta_dot * state_.theta_dot * sintheta) / total_mass;
  const double thetaacc =
      (kGravity * sintheta - costheta * temp) /
      (pole_length_ * (4.0 / 3.0 - pole_mass_ * costheta * costheta / total_mass));
  const double xacc = temp - polemass_length * thetaacc * costheta / total_mass;
  // Euler: positions advance with the old velocities.
  state_.x += kTau * state_.x_dot;
  state_.x_dot += kTau * xacc;
  state_.theta += kTau * state_.theta_dot;
  state_.theta_dot += kTau * thetaacc;
  const bool terminated = state_.x < -kXThreshold || state_.x > kXThreshold ||
                          state_.theta < -kThetaThreshold || state_.theta > kThetaThreshold;
  // Gymnasium pays +1 on the terminating step too.
  return {1.0, terminated};
}

void CartPole::observe(Eigen::VectorXf& observation) const {
  observation[0] = static_cast<float>(state_.x);
  observation[1] = static_cast<float>(state_.x_dot);
  observation[2] = static_cast<float>(state_.theta);
  observation[3] = static_cast<float>(state_.theta_dot);
}

}  // namespace bcpo::native
