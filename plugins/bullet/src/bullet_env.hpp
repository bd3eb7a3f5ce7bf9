#pragma once
// Internal to the Bullet backend: the Env simulating one of the six tasks of bcpo_envs with
// Bullet 3's btMultiBody, shared by the plugin library and its unit tests (which reach the state
// through the hooks below; the Env interface has none).
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bcpo/config.hpp"
#include "bcpo/env.hpp"
#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_rules.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/rng.hpp"
#include "bullet_world.hpp"

namespace bcpo::bullet {

// The tasks this backend simulates, in the order of bcpo_envs.
const std::vector<std::string>& supported_tasks();

class BulletEnv final : public Env {
 public:
  // `raw_physics`: the benchmark mode (config key raw_physics): step() only clips the action
  // and runs frame_skip physics steps (motor, damping and stiffness torques, then Bullet's
  // stepSimulation); no observation, reward, health or instability check (bcpo bench env).
  BulletEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
            const WorldOptions& options = {}, bool raw_physics = false);
  ~BulletEnv() override;

  const EnvInfo& info() const override { return info_; }
  const Context& context() const override;
  void seed(std::uint64_t seed) override;
  void reset(Eigen::VectorXf& observation) override;
  void step(std::span<const float> action, StepResult& result) override;
  double total_mass() const override;

  const envs::TaskSpec& spec() const { return spec_; }
  bool raw_physics() const { return raw_; }
  int steps() const { return steps_; }

  // Test hooks.
  const BulletWorld& world() const { return *world_; }
  std::span<const double> qpos() const { return qpos_; }
  std::span<const double> qvel() const { return qvel_; }
  // Sets qpos and qvel of the running episode (as Gymnasium's set_state).
  void set_state(std::span<const double> qpos, std::span<const double> qvel);
  void observe(Eigen::VectorXf& observation) const;
  bool healthy() const;
  const envs::RewardTerms& last_reward_terms() const { return terms_; }
  // How often the world was rebuilt for a new context.
  int context_applications() const { return context_applications_; }

 protected:
  void apply_context(const Context& context) override { pending_ = context; }

 private:
  enum class Phase { before_first_reset, running, ended };

  void rebuild(const Context& context);
  double forward_position() const;
  void check_instability();
  [[noreturn]] void fail_step(const std::string& what);

  const envs::TaskSpec& spec_;
  envs::TaskParams params_;
  WorldOptions options_;
  bool raw_ = false;
  EnvInfo info_;
  const envs::TaskModel& defaults_;  // the model at the default context
  std::unique_ptr<BulletWorld> world_;
  std::vector<double> qpos_, qvel_, ctrl_;
  int torso_ = -1;
  double mass_sum_ = 0.0;

  Context pending_;
  Context active_;
  int context_applications_ = 0;
  Rng rng_;
  int steps_ = 0;
  Phase phase_ = Phase::before_first_reset;
  bool last_terminated_ = false;
  envs::RewardTerms terms_;
};

// The plugin's config keys: those of bcpo_envs (task, max_steps, ...), solver_iterations and
// raw_physics; `task` is limited to supported_tasks().
ConfigSchema config_schema();
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::bullet
