#pragma once
// Internal to the Bullet backend: the Env of one task, a CoordinateEnv (bcpo_envs) over a
// BulletWorld per context, shared by the plugin library and its unit tests.
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/envs/coordinate_env.hpp"
#include "bullet_world.hpp"

namespace bcpo::bullet {

// The tasks this backend simulates, in the order of bcpo_envs.
const std::vector<std::string>& supported_tasks();

class BulletEnv final : public envs::CoordinateEnv {
 public:
  BulletEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
            const WorldOptions& options = {}, bool raw_physics = false);

  // The world of the current context (test hook).
  const BulletWorld& world() const { return static_cast<const BulletWorld&>(physics()); }
};

// The plugin's config keys: those of bcpo_envs (task, max_steps, ...), solver_iterations,
// friction_cfm and raw_physics; `task` is limited to supported_tasks().
ConfigSchema config_schema();
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::bullet
