// Loads fine; its factory throws, as a plugin does that rejects its arguments.
#include <stdexcept>

#include "sampler_stub.hpp"

static bcpo::PluginManifest manifest() {
  return {{bcpo::context_sampler_plugin(
      "explodes", "0.0.1", "a sampler whose factory throws", bcpo::ConfigSchema{},
      [](const bcpo::ConfigSection&,
         const bcpo::SamplerArgs&) -> std::unique_ptr<bcpo::ContextSampler> {
        throw std::runtime_error("deliberate failure in the factory");
      })}};
}
BCPO_PLUGIN(manifest)
