// The task-independent part of the native backend: episode bookkeeping, config and factory.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "bcpo/error.hpp"
#include "native_tasks.hpp"

namespace bcpo::native {

NativeEnv::NativeEnv(EnvInfo info)
    : info_(std::move(info)),
      pending_(info_.context_space.defaults()),
      active_(pending_),
      // A fixed stream until seed() is called, so even an unseeded env is reproducible.
      rng_(Rng::derive(0, "native-env")) {}

const Context& NativeEnv::context() const {
  return phase_ == Phase::running ? active_ : pending_;
}

void NativeEnv::seed(std::uint64_t seed) {
  rng_ = Rng::derive(seed, "native-env");
}

void NativeEnv::reset(Eigen::VectorXf& observation) {
  active_ = pending_;
  load_context(active_);
  reset_state(rng_);
  steps_ = 0;
  phase_ = Phase::running;
  observation.resize(static_cast<Eigen::Index>(info_.observation_space.dim()));
  observe(observation);
}

void NativeEnv::step(std::span<const float> action, StepResult& result) {
  if (phase_ != Phase::running) {
    const std::string where = "native/" + info_.task + ": step() ";
    if (phase_ == Phase::before_first_reset)
      throw Error(where + "before the first reset()");
    throw Error(where + "after the episode ended (" +
                (last_terminated_ ? "terminated" : "truncated") + " at step " +
                std::to_string(steps_) + "); call reset() first");
  }
  if (action.size() != info_.action_space.dim()) {
    throw Error("native/" + info_.task + ": action has " + std::to_string(action.size()) +
                " values, the action space has " + std::to_string(info_.action_space.dim()));
  }
  // Out-of-range actions are clipped (a tanh policy reaches the bounds), but NaN has no
  // meaningful clip and would silently poison the state.
  if (std::isnan(action[0]))
    throw Error("native/" + info_.task + ": action[0] is NaN");
  const double a =
      std::clamp(static_cast<double>(action[0]), static_cast<double>(info_.action_space.low[0]),
                 static_cast<double>(info_.action_space.high[0]));

  const Outcome outcome = advance(a);
  ++steps_;
  result.reward = outcome.reward;
  result.terminated = outcome.terminated;
  result.truncated = steps_ >= info_.max_steps;
  // A no-op after the first step: the caller's vector keeps its size and storage.
  result.observation.resize(static_cast<Eigen::Index>(info_.observation_space.dim()));
  observe(result.observation);
  if (result.done()) {
    phase_ = Phase::ended;
    last_terminated_ = result.terminated;
  }
}

ConfigSchema config_schema() {
  ConfigSchema schema;
  schema.string("task", "cartpole", "which analytic task to simulate")
      .one_of({"cartpole", "pendulum"});
  // No default: absent means the task's own limit, which differs between tasks.
  schema
      .optional("max_steps", ParamType::integer,
                "steps before an episode is truncated (default: 500 cartpole, 200 pendulum)")
      .at_least(1)
      .at_most(std::numeric_limits<int>::max());
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const std::string task = cfg.has("task") ? cfg.string("task") : std::string("cartpole");
  int max_steps = 0;
  if (cfg.has("max_steps")) {
    // Checked again here because the factory can be called on a section nobody validated.
    const std::int64_t n = cfg.integer("max_steps");
    if (n < 1 || n > std::numeric_limits<int>::max()) {
      cfg.fail("max_steps", "must be an integer >= 1, got " + std::to_string(n));
    }
    max_steps = static_cast<int>(n);
  }
  if (task == "cartpole") {
    return std::make_unique<CartPole>(max_steps > 0 ? max_steps : CartPole::kDefaultMaxSteps);
  }
  if (task == "pendulum") {
    return std::make_unique<Pendulum>(max_steps > 0 ? max_steps : Pendulum::kDefaultMaxSteps);
  }
  cfg.fail("task", "unknown native task '" + task + "'; expected one of: cartpole, pendulum");
}

}  // namespace bcpo::native
