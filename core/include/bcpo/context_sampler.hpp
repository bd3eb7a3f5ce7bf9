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
//    single value contributes a factor 1) and the counting measure over categorical features
//    (a categorical contributes the probability of its category); 0 outside the train ranges. The
//    trainer uses the ratio of densities now and at collection time as an importance weight.
//  - A categorical feature's value is a category index: draw it with draw_category() unless the
//    sampler has its own rule for it (the curriculum does not bin it).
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

// A category index of a categorical feature, drawn with its weights restricted to its train
// range (equally likely without weights). One draw of rng.uniform().
double draw_category(const ContextFeature& feature, Rng& rng);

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
