#include <memory>

#include "bcpo/plugin.hpp"
#include "td3.hpp"

namespace {

bcpo::PluginManifest td3_manifest() {
  return {{bcpo::agent_plugin(
      "td3", "1.0.0",
      "TD3: deterministic tanh actor, twin critics, target policy smoothing, delayed actor updates",
      bcpo::td3::config_schema(), [](const bcpo::ConfigSection& cfg, const bcpo::AgentArgs& args) {
        return std::make_unique<bcpo::td3::Td3>(bcpo::td3::options_from_config(cfg, args), args);
      })}};
}

}  // namespace

BCPO_PLUGIN(td3_manifest)
