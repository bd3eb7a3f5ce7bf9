#include <memory>

#include "bcpo/plugin.hpp"
#include "kl.hpp"

namespace {

bcpo::PluginManifest kl_manifest() {
  return {{bcpo::encoder_plugin(
      "kl", "1.0.0",
      "variational information bottleneck: Gaussian q(z | O_k), KL to N(0, I), Gaussian decoder",
      bcpo::kl::config_schema(), [](const bcpo::ConfigSection& cfg, const bcpo::EncoderArgs& args) {
        return std::make_unique<bcpo::kl::KlEncoder>(bcpo::kl::options_from_config(cfg), args);
      })}};
}

}  // namespace

BCPO_PLUGIN(kl_manifest)
