#include <memory>

#include "bcpo/plugin.hpp"
#include "curriculum_sampler.hpp"

namespace {

bcpo::PluginManifest manifest() {
  return {{bcpo::context_sampler_plugin(
      "curriculum", "1.0.0",
      "context bins growing over training, sampled by a softmax over their average return",
      bcpo::plugins::curriculum_schema(),
      [](const bcpo::ConfigSection& cfg, const bcpo::SamplerArgs& args) {
        return std::make_unique<bcpo::plugins::CurriculumSampler>(
            args.context_space, bcpo::plugins::curriculum_options(cfg, args.context_space));
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
