#pragma once
// The context cut into N bins for the sufficiency check (seed, section 5): the I(C;Z) estimate
// is taken over these bins, and the window is sufficient when it reaches the Fano bound
// (1 - delta) log N - log 2 of them (identifying the bin with error at most delta).
//
// The varied real features' train ranges are cut evenly, about `target_bins` cells in all; a
// categorical feature has a bin per category of its train range; a feature fixed in training
// adds no bins (one bin in all when nothing varies).
#include <cstddef>
#include <vector>

#include "bcpo/context.hpp"

namespace bcpo {

class ContextBins {
 public:
  ContextBins(const ContextSpace& space, int target_bins);

  int count() const { return count_; }
  // The bin of a context inside the train ranges (values past an edge go to the edge's bin).
  int of(const Context& context) const;
  // (1 - delta) log N - log 2, in nats.
  double fano_bound(double delta) const;

 private:
  const ContextSpace* space_;
  std::vector<std::size_t> active_features_;
  std::vector<int> bins_of_feature_;  // per active feature
  int count_ = 1;
};

}  // namespace bcpo
