#include <memory>

#include "bcpo/plugin.hpp"
#include "dr_encoder.hpp"

namespace {

bcpo::PluginManifest manifest() {
  return {{bcpo::encoder_plugin(
      "dr", "1.0.0", "domain randomization: no latent, the agent sees the state only",
      bcpo::ConfigSchema{}, [](const bcpo::ConfigSection&, const bcpo::EncoderArgs&) {
        return std::make_unique<bcpo::plugins::DrEncoder>();
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
