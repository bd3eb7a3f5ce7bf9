#pragma once
// Internal to the MuJoCo backend: the Env simulating one of the six tasks of bcpo_envs, shared
// by the plugin library and its unit tests (which reach the MuJoCo state through the hooks
// below; the Env interface has none).
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bcpo/config.hpp"
#include "bcpo/env.hpp"
#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_rules.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/rng.hpp"
#include "mujoco_model.hpp"

namespace bcpo::mujoco {

using envs::RewardTerms;

class MujocoEnv final : public Env {
 public:
  // `raw_physics`: the benchmark mode (config key raw_physics): step() only copies the action
  // into ctrl and runs frame_skip mj_step calls; no observation, reward, health check or
  // instability check. Used by `bcpo bench env` to time plain MuJoCo on the same model.
  MujocoEnv(const envs::TaskSpec& spec, const envs::TaskParams& params, bool raw_physics = false);
  ~MujocoEnv() override;

  const EnvInfo& info() const override { return info_; }
  const Context& context() const override;
  void seed(std::uint64_t seed) override;
  void reset(Eigen::VectorXf& observation) override;
  void step(std::span<const float> action, StepResult& result) override;
  // Sum of the body masses under context(): kappa * the model's total at kappa = 1, or for
  // CartPole the cart and pole masses (and the other bodies' defaults).
  double total_mass() const override;

  const envs::TaskSpec& spec() const { return spec_; }
  const envs::TaskParams& params() const { return params_; }
  bool raw_physics() const { return raw_; }
  int steps() const { return steps_; }

  // Test hooks.
  const mjModel* model() const { return m_.get(); }
  mjData* data() { return d_.get(); }
  const mjData* data() const { return d_.get(); }
  // Sets qpos and qvel of the running episode and recomputes the derived state (mj_forward), as
  // Gymnasium's set_state.
  void set_state(std::span<const double> qpos, std::span<const double> qvel);
  // The observation of the current state.
  void observe(Eigen::VectorXf& observation) const;
  // Whether the current state is healthy (always true for tasks that cannot be unhealthy;
  // CartPole: within its thresholds).
  bool healthy() const;
  const RewardTerms& last_reward_terms() const { return terms_; }
  // The model's body masses at kappa = 1 (the compiled model).
  const std::vector<double>& default_body_mass() const { return default_mass_; }
  // How often the physics constants were recomputed (mj_setConst) for a new context.
  int context_applications() const { return context_applications_; }

 protected:
  void apply_context(const Context& context) override { pending_ = context; }

 private:
  enum class Phase { before_first_reset, running, ended };

  void check_model() const;
  void apply_physics(const Context& context);
  double forward_position() const;
  void check_instability();
  [[noreturn]] void fail_step(const std::string& what);

  const envs::TaskSpec& spec_;
  envs::TaskParams params_;
  bool raw_ = false;
  EnvInfo info_;
  ModelPtr m_;
  DataPtr d_;

  // The compiled model's values, from which every context is applied.
  std::vector<double> default_mass_;
  std::vector<double> default_inertia_;  // 3 per body
  std::vector<double> default_ipos_;     // 3 per body
  std::vector<double> default_geom_size_;
  std::vector<double> default_geom_pos_;
  std::vector<double> default_geom_rbound_;
  double default_total_mass_ = 0.0;
  double mass_sum_ = 0.0;                       // sum of body masses of the running episode
  int torso_ = -1;                              // body index of the torso (Ant's forward position)
  int cart_ = -1, pole_ = -1, pole_geom_ = -1;  // CartPole
  double pole_radius_ = 0.0;

  Context pending_;
  Context active_;
  bool physics_matches_active_ = false;  // the model's parameters are those of active_
  int context_applications_ = 0;
  Rng rng_;
  int steps_ = 0;
  Phase phase_ = Phase::before_first_reset;
  bool last_terminated_ = false;
  RewardTerms terms_;
  std::array<int, mjNWARNING> warnings_at_reset_{};
};

// The plugin's config keys: those of bcpo_envs (task, max_steps, ...) and raw_physics.
ConfigSchema config_schema();
// Builds the env a validated config section asks for.
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::mujoco
