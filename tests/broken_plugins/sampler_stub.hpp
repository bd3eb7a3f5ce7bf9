#pragma once
// A minimal context sampler for the registry's broken-plugin tests: always the defaults.
#include <istream>
#include <memory>
#include <ostream>

#include "bcpo/plugin.hpp"

namespace bcpo::test {

class FixedSampler final : public ContextSampler {
 public:
  explicit FixedSampler(ContextSpace space) : space_(std::move(space)) {}
  Context sample(Rng&) override { return space_.defaults(); }
  void observe(const Context&, double) override {}
  double probability(const Context&) const override { return 1.0; }
  void save(std::ostream&) const override {}
  void load(std::istream&) override {}

 private:
  ContextSpace space_;
};

inline PluginEntry fixed_sampler_entry(std::string name, std::string description) {
  return context_sampler_plugin(std::move(name), "0.0.1", std::move(description), ConfigSchema{},
                                [](const ConfigSection&, const SamplerArgs& args) {
                                  return std::make_unique<FixedSampler>(args.context_space);
                                });
}

}  // namespace bcpo::test
