#pragma once
// The `uniform` context sampler: every feature independently uniform over its train range (a
// categorical one by its category weights).
#include "bcpo/context_sampler.hpp"

namespace bcpo::plugins {

class UniformSampler final : public ContextSampler {
 public:
  explicit UniformSampler(ContextSpace space);

  Context sample(Rng& rng) override;
  void observe(const Context&, double) override {}
  double probability(const Context& context) const override;
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

 private:
  ContextSpace space_;
  double density_ = 1.0;  // product of 1 / width over the real features with a non-empty range
};

}  // namespace bcpo::plugins
