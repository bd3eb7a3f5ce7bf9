// A context sampler that breaks its contract: every context ten times its feature's train
// high (inside the validity bounds, outside the train range). The trainer must name it.
#include <memory>

#include "sampler_stub.hpp"

namespace {

class StraySampler final : public bcpo::ContextSampler {
 public:
  explicit StraySampler(bcpo::ContextSpace space) : space_(std::move(space)) {}
  bcpo::Context sample(bcpo::Rng&) override {
    bcpo::Context c = space_.defaults();
    for (std::size_t f = 0; f < space_.size(); ++f)
      c.values[f] = std::min(space_[f].train.high * 10, space_[f].valid.high);
    return c;
  }
  void observe(const bcpo::Context&, double) override {}
  double probability(const bcpo::Context&) const override { return 1.0; }
  void save(std::ostream&) const override {}
  void load(std::istream&) override {}

 private:
  bcpo::ContextSpace space_;
};

}  // namespace

static bcpo::PluginManifest manifest() {
  return {{bcpo::context_sampler_plugin(
      "stray", "0.0.1", "samples outside the train ranges", bcpo::ConfigSchema{},
      [](const bcpo::ConfigSection&, const bcpo::SamplerArgs& args) {
        return std::make_unique<StraySampler>(args.context_space);
      })}};
}
BCPO_PLUGIN(manifest)
