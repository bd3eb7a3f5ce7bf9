// The Box2D backend's plugin entry points. Kept apart from the env sources so that the unit
// tests can link those without exporting a second manifest.
#include "bcpo/plugin.hpp"
#include "box2d_env.hpp"

namespace {

bcpo::PluginManifest box2d_manifest() {
  std::string tasks;
  for (const auto& t : bcpo::box2d::supported_tasks())
    tasks += (tasks.empty() ? "" : ", ") + t;
  return {{bcpo::env_backend_plugin(
      "box2d", "1.0.0", "Box2D 2.4 physics in the x-z plane: " + tasks,
      bcpo::box2d::config_schema(),
      [](const bcpo::ConfigSection& cfg) { return bcpo::box2d::make_env(cfg); })}};
}

}  // namespace

BCPO_PLUGIN(box2d_manifest)
