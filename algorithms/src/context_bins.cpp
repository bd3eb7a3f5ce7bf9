#include "bcpo/context_bins.hpp"

#include <algorithm>
#include <cmath>

namespace bcpo {

ContextBins::ContextBins(const ContextSpace& space, int target_bins) : space_(&space) {
  std::size_t real_features = 0;
  int category_cells = 1;
  for (std::size_t i = 0; i < space.size(); ++i) {
    const ContextFeature& f = space[i];
    if (f.categorical()) {
      const int k = static_cast<int>(f.categories_in(f.train).size());
      if (k > 1) {
        active_features_.push_back(i);
        category_cells *= k;
      }
    } else if (f.train.width() > 0) {
      active_features_.push_back(i);
      ++real_features;
    }
  }
  if (active_features_.empty())
    return;
  const double per = real_features == 0
                         ? 1.0
                         : std::pow(static_cast<double>(target_bins) / category_cells,
                                    1.0 / static_cast<double>(real_features));
  const int real_bins = std::max(2, static_cast<int>(std::lround(per)));
  count_ = 1;
  for (std::size_t i : active_features_) {
    const ContextFeature& f = space[i];
    const int bins =
        f.categorical() ? static_cast<int>(f.categories_in(f.train).size()) : real_bins;
    bins_of_feature_.push_back(bins);
    count_ *= bins;
  }
}

int ContextBins::of(const Context& context) const {
  int cell = 0;
  for (std::size_t k = 0; k < active_features_.size(); ++k) {
    const std::size_t i = active_features_[k];
    const int bins = bins_of_feature_[k];
    const ContextFeature& feature = (*space_)[i];
    const Range& r = feature.train;
    // A categorical's categories in its train range are the consecutive indices from r.low.
    const double offset = context.values[i] - r.low;
    const int raw = feature.categorical() ? static_cast<int>(offset)
                                          : static_cast<int>(std::floor(offset / r.width() * bins));
    cell = cell * bins + std::clamp(raw, 0, bins - 1);
  }
  return cell;
}

double ContextBins::fano_bound(double delta) const {
  return (1.0 - delta) * std::log(static_cast<double>(count_)) - std::log(2.0);
}

}  // namespace bcpo
