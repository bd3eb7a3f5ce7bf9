#include <memory>

#include "bcpo/plugin.hpp"
#include "oracle_encoder.hpp"

namespace {

bcpo::PluginManifest manifest() {
  return {{bcpo::encoder_plugin(
      "oracle", "1.0.0",
      "privileged baseline: z is the true context normalized to [-1, 1] over its train range",
      bcpo::ConfigSchema{}, [](const bcpo::ConfigSection&, const bcpo::EncoderArgs& args) {
        return std::make_unique<bcpo::plugins::OracleEncoder>(args.context_space);
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
