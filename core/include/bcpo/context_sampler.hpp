#pragma once
// The context-sampler interface: which physical parameters the next training episode gets.
//
// Contract:
//  - sample() draws a context whose every value lies inside the feature's train range of this
//    run (SamplerArgs::context_space), using only the given Rng.
//  - observe(c, R) reports the return R of an episode run at context c (a curriculum orders its
//    bins by it; a uniform sampler ignores it).
//  - probability(c) is the current density of c under the sampler, with respect to Lebesgue
//    measure over the features whose train range has positive width (a feature fixed to a
//    single value contributes a factor 1); 0 outside the train ranges. The trainer uses the
//    ratio of densities now and at collection time as an importance weight.
//  - save()/load() carry the sampler's adaptive state (none for uniform) across checkpoints.
#include <cstdint>
#include <iosfwd>
#include "bcpo/export.hpp"

#include "bcpo/context.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

struct SamplerArgs {
  ContextSpace context_space;  // each feature's `train` range is the one this run samples from
};

class BCPO_API ContextSampler {
 public:
  virtual ~ContextSampler() = default;

  virtual Context sample(Rng& rng) = 0;
  virtual void observe(const Context& context, double episode_return) = 0;
  virtual double probability(const Context& context) const = 0;

  virtual void save(std::ostream& out) const = 0;
  virtual void load(std::istream& in) = 0;
};

}  // namespace bcpo
