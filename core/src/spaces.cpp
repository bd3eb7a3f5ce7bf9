#include "bcpo/spaces.hpp"

#include <cmath>

#include "bcpo/error.hpp"

namespace bcpo {

BoxSpace BoxSpace::unbounded(std::size_t dim) {
  const float inf = std::numeric_limits<float>::infinity();
  return BoxSpace{std::vector<float>(dim, -inf), std::vector<float>(dim, inf)};
}

BoxSpace BoxSpace::uniform_bounds(std::size_t dim, float low, float high) {
  return BoxSpace{std::vector<float>(dim, low), std::vector<float>(dim, high)};
}

bool BoxSpace::bounded() const {
  for (std::size_t i = 0; i < low.size(); ++i) {
    if (!std::isfinite(low[i]) || !std::isfinite(high[i]))
      return false;
  }
  return true;
}

bool BoxSpace::contains(std::span<const float> x) const {
  if (x.size() != dim())
    return false;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(x[i] >= low[i] && x[i] <= high[i]))
      return false;
  }
  return true;
}

void BoxSpace::check(const std::string& what) const {
  if (low.size() != high.size()) {
    throw Error(what + ": low has " + std::to_string(low.size()) + " bounds, high has " +
                std::to_string(high.size()));
  }
  for (std::size_t i = 0; i < low.size(); ++i) {
    if (!(low[i] <= high[i])) {
      throw Error(what + ": dimension " + std::to_string(i) + " has low " + std::to_string(low[i]) +
                  " > high " + std::to_string(high[i]));
    }
  }
}

}  // namespace bcpo
