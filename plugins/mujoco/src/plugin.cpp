// The MuJoCo backend's plugin entry points. Kept apart from the env sources so that the unit
// tests can link those without exporting a second manifest.
#include <memory>

#include "bcpo/plugin.hpp"
#include "mujoco_env.hpp"

namespace {

bcpo::PluginManifest mujoco_manifest() {
  return {{bcpo::env_backend_plugin(
      "mujoco", "1.0.0",
      "MuJoCo 2.2 physics: cartpole, hopper, walker2d, halfcheetah, ant, humanoid (Gymnasium v4)",
      bcpo::mujoco::config_schema(),
      [](const bcpo::ConfigSection& cfg) { return bcpo::mujoco::make_env(cfg); })}};
}

}  // namespace

BCPO_PLUGIN(mujoco_manifest)
