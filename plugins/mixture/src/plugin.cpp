// The mixture backend's plugin entry points.
#include "bcpo/plugin.hpp"
#include "mixture_env.hpp"

namespace {

bcpo::PluginManifest mixture_manifest() {
  return {{bcpo::env_backend_plugin(
      "mixture", "1.0.0",
      "engine randomization: each episode on one of several backends, the engine a categorical "
      "context feature",
      bcpo::plugins::mixture_schema(),
      [](const bcpo::ConfigSection& cfg, const bcpo::EnvArgs& args) {
        return bcpo::plugins::make_mixture_env(cfg, args);
      })}};
}

}  // namespace

BCPO_PLUGIN(mixture_manifest)
