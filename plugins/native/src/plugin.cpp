// The native backend's plugin entry points. Kept apart from the task sources so that the unit
// tests can link those without exporting a second manifest.
#include <memory>

#include "bcpo/plugin.hpp"
#include "native_tasks.hpp"

namespace {

bcpo::PluginManifest native_manifest() {
  return {{bcpo::env_backend_plugin(
      "native", "1.0.0", "analytic pendulum and cartpole (Gymnasium equations), no physics engine",
      bcpo::native::config_schema(),
      [](const bcpo::ConfigSection& cfg) { return bcpo::native::make_env(cfg); })}};
}

}  // namespace

BCPO_PLUGIN(native_manifest)
