#pragma once
// Internal to the Box2D backend: the Env of one planar task, a CoordinateEnv (bcpo_envs) over a
// Box2dWorld per context, shared by the plugin library and its unit tests.
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/envs/coordinate_env.hpp"
#include "box2d_world.hpp"

namespace bcpo::box2d {

// The planar tasks this backend simulates: cartpole, hopper, walker2d, halfcheetah.
const std::vector<std::string>& supported_tasks();

class Box2dEnv final : public envs::CoordinateEnv {
 public:
  Box2dEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
           const WorldOptions& options = {}, bool raw_physics = false);

  // The world of the current context (test hook).
  const Box2dWorld& world() const { return static_cast<const Box2dWorld&>(physics()); }
};

// The plugin's config keys: those of bcpo_envs (task, max_steps, ...), velocity_iterations,
// position_iterations and raw_physics; `task` is limited to supported_tasks().
ConfigSchema config_schema();
std::unique_ptr<Env> make_env(const ConfigSection& cfg);

}  // namespace bcpo::box2d
