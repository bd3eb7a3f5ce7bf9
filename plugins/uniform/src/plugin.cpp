#include <memory>

#include "bcpo/plugin.hpp"
#include "uniform_sampler.hpp"

namespace {

bcpo::PluginManifest manifest() {
  return {{bcpo::context_sampler_plugin(
      "uniform", "1.0.0", "each context feature independently uniform over its train range",
      bcpo::ConfigSchema{}, [](const bcpo::ConfigSection&, const bcpo::SamplerArgs& args) {
        return std::make_unique<bcpo::plugins::UniformSampler>(args.context_space);
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
