#include <memory>

#include "bcpo/plugin.hpp"
#include "infonce.hpp"

namespace {

bcpo::PluginManifest infonce_manifest() {
  return {{bcpo::encoder_plugin(
      "infonce", "1.0.0",
      "contrastive information bottleneck: Gaussian q(z | O_k), InfoNCE on same-context windows, "
      "KL to N(0, I)",
      bcpo::infonce::config_schema(),
      [](const bcpo::ConfigSection& cfg, const bcpo::EncoderArgs& args) {
        return std::make_unique<bcpo::infonce::InfoNceEncoder>(
            bcpo::infonce::options_from_config(cfg), args);
      })}};
}

}  // namespace

BCPO_PLUGIN(infonce_manifest)
