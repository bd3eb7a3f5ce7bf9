#pragma once
// The environment interface every physics backend (mujoco, bullet, box2d, native) implements.
//
// Contract:
//  - A backend plugin makes one Env per (task, config); the task's spaces and context features
//    are fixed for the Env's lifetime (info()).
//  - set_context(c) validates c against the features' validity bounds (throwing ContextError
//    with the feature name and bounds) and takes effect at the next reset(): an episode never
//    changes physics half-way.
//  - seed(s) makes every later reset and step a deterministic function of s and the actions.
//    The trainer calls it before every episode with a fresh seed from a stream it checkpoints,
//    so a backend may own an Rng seeded from s and need not save it.
//  - reset() starts an episode and writes the first observation; step() advances one control
//    step (frame_skip physics steps) and writes the next observation, the reward, and whether
//    the episode ended by termination (a terminal state: no bootstrapping) or by truncation (the
//    time limit: the value of the next state still counts). Both can be true at once only when
//    the last allowed step also reaches a terminal state; trainers treat that as terminated.
//  - step() after the episode ended, or before the first reset(), throws bcpo::Error; so does an
//    action of the wrong size or with a NaN (infinite values are clipped like any other).
//  - Observations and actions are float32; actions outside the action space are clipped by the
//    backend, not refused (a tanh policy can reach the bound exactly).
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include "bcpo/export.hpp"

#include <Eigen/Core>

#include "bcpo/context.hpp"
#include "bcpo/spaces.hpp"

namespace bcpo {

struct EnvInfo {
  std::string backend;  // "mujoco", "bullet", "box2d", "native"
  std::string task;     // "cartpole", "hopper", ...
  BoxSpace observation_space;
  BoxSpace action_space;
  ContextSpace context_space;
  double dt = 0.0;     // seconds of simulated time per step()
  int frame_skip = 1;  // physics steps per step()
  int max_steps = 0;   // truncation limit of an episode
};

struct StepResult {
  Eigen::VectorXf observation;
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  bool done() const { return terminated || truncated; }
};

class BCPO_API Env {
 public:
  virtual ~Env() = default;

  virtual const EnvInfo& info() const = 0;

  // Validates, then stores the context for the next reset().
  void set_context(const Context& context) {
    info().context_space.validate(context);
    apply_context(context);
  }
  // During an episode: the context of that episode. Between episodes (before the first reset,
  // after the end of one): the context the next reset() will apply.
  virtual const Context& context() const = 0;

  virtual void seed(std::uint64_t seed) = 0;
  virtual void reset(Eigen::VectorXf& observation) = 0;
  virtual void step(std::span<const float> action, StepResult& result) = 0;

  // Total mass of the simulated bodies under the current context (NaN where meaningless).
  virtual double total_mass() const { return std::numeric_limits<double>::quiet_NaN(); }

  // The state in MuJoCo's generalized coordinates of the task's engine-neutral model (qpos: nq
  // values), which renderers draw whichever engine simulated it; after reset() or step(), valid
  // until the next call. Empty for a backend with no such coordinates (native).
  virtual std::span<const double> generalized_coordinates() const { return {}; }

 protected:
  // Called with an already validated context.
  virtual void apply_context(const Context& context) = 0;
};

// Why an Env with info `b` cannot stand in for one with info `a` (the same policy driving it):
// another task, observation or action size or bounds, context features (names, default,
// ranges, categories), control step or time limit. "" when it can.
std::string env_difference(const EnvInfo& a, const EnvInfo& b);

}  // namespace bcpo
