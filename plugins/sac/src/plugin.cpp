#include <memory>

#include "bcpo/plugin.hpp"
#include "sac.hpp"

namespace {

bcpo::PluginManifest sac_manifest() {
  return {{bcpo::agent_plugin(
      "sac", "1.0.0", "Soft Actor-Critic: tanh-Gaussian actor, twin critics, fixed or tuned alpha",
      bcpo::sac::config_schema(), [](const bcpo::ConfigSection& cfg, const bcpo::AgentArgs& args) {
        return std::make_unique<bcpo::sac::Sac>(bcpo::sac::options_from_config(cfg, args), args);
      })}};
}

}  // namespace

BCPO_PLUGIN(sac_manifest)
