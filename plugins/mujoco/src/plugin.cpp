// The MuJoCo backend's plugin entry points. Kept apart from the env sources so that the unit
// tests can link those without exporting a second manifest.
#include <memory>

#include "bcpo/plugin.hpp"
#include "mujoco_env.hpp"
#include "mujoco_renderer.hpp"

namespace {

bcpo::PluginManifest mujoco_manifest() {
  return {{bcpo::env_backend_plugin(
               "mujoco", "1.0.0",
               "MuJoCo 2.2 physics: cartpole, hopper, walker2d, halfcheetah, ant, humanoid "
               "(Gymnasium v4)",
               bcpo::mujoco::config_schema(),
               [](const bcpo::ConfigSection& cfg) { return bcpo::mujoco::make_env(cfg); }),
#ifdef BCPO_MUJOCO_RENDERER
           bcpo::renderer_plugin(
               "mujoco", "1.0.0",
               "MuJoCo 2.2's renderer on OSMesa (headless): any engine's state, drawn in MuJoCo's "
               "coordinates of the task's model",
               bcpo::mujoco::renderer_schema(), bcpo::mujoco::make_renderer)
#endif
  }};
}

}  // namespace

BCPO_PLUGIN(mujoco_manifest)
