// The Bullet backend's plugin entry points. Kept apart from the env sources so that the unit
// tests can link those without exporting a second manifest.
#include "bcpo/plugin.hpp"
#include "bullet_env.hpp"

namespace {

bcpo::PluginManifest bullet_manifest() {
  std::string tasks;
  for (const auto& t : bcpo::bullet::supported_tasks())
    tasks += (tasks.empty() ? "" : ", ") + t;
  return {{bcpo::env_backend_plugin(
      "bullet", "1.0.0", "Bullet 3.24 physics (btMultiBody, float64): " + tasks,
      bcpo::bullet::config_schema(),
      [](const bcpo::ConfigSection& cfg) { return bcpo::bullet::make_env(cfg); })}};
}

}  // namespace

BCPO_PLUGIN(bullet_manifest)
