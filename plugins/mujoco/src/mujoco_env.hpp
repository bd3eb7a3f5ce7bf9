#pragma once
// Internal to the MuJoCo backend: the Env of one of the six tasks of bcpo_envs, a CoordinateEnv
// (bcpo_envs) over a MujocoWorld, shared by the plugin library and its unit tests (which reach
// the MuJoCo state through the hooks below; the Env interface has none).
#include <memory>

#include <mujoco/mujoco.h>

#include "bcpo/config.hpp"
#include "bcpo/envs/coordinate_env.hpp"
#include "mujoco_world.hpp"

namespace bcpo::mujoco {

class MujocoEnv final : public envs::CoordinateEnv {
 public:
  // `raw_physics`: the benchmark mode (config key raw_physics): step() only clips the action
  // into ctrl and runs frame_skip mj_step calls; no observation, reward, health check or
  // instability check. Used by `bcpo bench env` to time plain MuJoCo on the same model.
  MujocoEnv(const envs::TaskSpec& spec, const envs::TaskParams& params, bool raw_physics = false);

  // Sum of the body masses under context(): kappa * the model's total at kappa = 1, or for
  // CartPole the cart and pole masses (and the other bodies' defaults).
  double total_mass() const override { return world().total_mass(context()); }

  // Test hooks. One world lives as long as the Env: contexts change its model in place.
  const MujocoWorld& world() const { return static_cast<const MujocoWorld&>(physics()); }
  const mjModel* model() const { return world().mj_model(); }
  mjData* data() { return static_cast<MujocoWorld&>(mutable_physics()).mj_data(); }
  const mjData* data() const { return world().mj_data(); }
};

// The plugin's config keys: those of bcpo_envs (task, max_steps, ...) and raw_physics.
ConfigSchema config_schema();
// Builds the env a validated config section asks for.
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::mujoco
