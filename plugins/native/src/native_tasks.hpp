#pragma once
// Internal to the native backend: the task classes, shared by the plugin library and its unit
// tests (which link them directly and use the state hooks below; the Env interface has none).
#include <array>
#include <cstdint>
#include <memory>
#include <numbers>
#include <span>
#include <string>

#include <Eigen/Core>

#include "bcpo/config.hpp"
#include "bcpo/context.hpp"
#include "bcpo/env.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::native {

// Episode bookkeeping common to the tasks: seeding, handing the context over at reset, the time
// limit, clipping and checking actions, and refusing step() outside an episode. A task supplies
// only its equations. Both tasks have a single actuator.
class NativeEnv : public Env {
 public:
  const EnvInfo& info() const override { return info_; }
  // The context of the running episode, or, between episodes, the one the next reset applies.
  const Context& context() const override;
  void seed(std::uint64_t seed) override;
  void reset(Eigen::VectorXf& observation) override;
  void step(std::span<const float> action, StepResult& result) override;

  // Steps taken in the current episode.
  int steps() const { return steps_; }

 protected:
  explicit NativeEnv(EnvInfo info);
  void apply_context(const Context& context) override { pending_ = context; }

  // Sets the physical parameters of a new episode from its (validated) context.
  virtual void load_context(const Context& context) = 0;
  virtual void reset_state(Rng& rng) = 0;
  struct Outcome {
    double reward = 0.0;
    bool terminated = false;
  };
  // Advances the state by one step under an action already clipped to the action space.
  virtual Outcome advance(double action) = 0;
  // Writes the observation of the current state into a vector of the right size.
  virtual void observe(Eigen::VectorXf& observation) const = 0;

 private:
  enum class Phase { before_first_reset, running, ended };

  EnvInfo info_;
  Context pending_;  // set by set_context, applied at the next reset
  Context active_;   // the physics of the running (or last) episode
  Rng rng_;
  int steps_ = 0;
  Phase phase_ = Phase::before_first_reset;
  bool last_terminated_ = false;
};

// Gymnasium Pendulum-v1: swing a pendulum up and hold it upright with a bounded torque.
class Pendulum final : public NativeEnv {
 public:
  struct State {
    double theta = 0.0;      // rad, 0 is upright; not wrapped
    double theta_dot = 0.0;  // rad/s, within +-kMaxSpeed
  };
  // Context feature order.
  enum Feature : std::size_t { kMass = 0, kLength = 1, kGravity = 2 };

  static constexpr double kDt = 0.05;
  static constexpr double kMaxTorque = 2.0;
  static constexpr double kMaxSpeed = 8.0;
  static constexpr int kDefaultMaxSteps = 200;

  static ContextSpace make_context_space();
  // Gymnasium's angle_normalize: maps to [-pi, pi) with Python's floored modulo.
  static double angle_normalize(double x);

  explicit Pendulum(int max_steps = kDefaultMaxSteps);

  double total_mass() const override;

  // Test hooks: the state of the running episode.
  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }

 private:
  void load_context(const Context& context) override;
  void reset_state(Rng& rng) override;
  Outcome advance(double torque) override;
  void observe(Eigen::VectorXf& observation) const override;

  State state_;
  double m_ = 1.0;
  double l_ = 1.0;
  double g_ = 10.0;
};

// Gymnasium CartPole-v1 with a continuous force and Euler integration: keep the pole upright by
// pushing the cart, within the track.
class CartPole final : public NativeEnv {
 public:
  struct State {
    double x = 0.0;          // m, cart position
    double x_dot = 0.0;      // m/s
    double theta = 0.0;      // rad, 0 is upright
    double theta_dot = 0.0;  // rad/s
  };
  enum Feature : std::size_t { kPoleMass = 0, kPoleLength = 1, kCartMass = 2 };

  static constexpr double kTau = 0.02;
  static constexpr double kGravity = 9.8;
  static constexpr double kForceMag = 10.0;
  static constexpr double kXThreshold = 2.4;
  static constexpr double kThetaThreshold = 12.0 * 2.0 * std::numbers::pi / 360.0;
  static constexpr int kDefaultMaxSteps = 500;

  static ContextSpace make_context_space();

  explicit CartPole(int max_steps = kDefaultMaxSteps);

  double total_mass() const override;
  // (x, theta): the slider and hinge of the MuJoCo model (envs/mujoco/cartpole.xml), whose
  // positive angle also tilts the tip towards +x, so renderers draw this CartPole too.
  std::span<const double> generalized_coordinates() const override {
    coordinates_ = {state_.x, state_.theta};
    return coordinates_;
  }

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }

 private:
  void load_context(const Context& context) override;
  void reset_state(Rng& rng) override;
  Outcome advance(double action) override;
  void observe(Eigen::VectorXf& observation) const override;

  State state_;
  mutable std::array<double, 2> coordinates_{};
  double pole_mass_ = 0.1;
  double pole_length_ = 0.5;  // half the pole's length, as Gymnasium's `length`
  double cart_mass_ = 1.0;
};

// The plugin's config keys (besides the reserved `backend`).
ConfigSchema config_schema();
// Builds the env a validated config section asks for.
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::native
