#pragma once
// Observation and action spaces: boxes of float32 values with per-dimension bounds.
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace bcpo {

struct BoxSpace {
  std::vector<float> low;   // size == dim(); -inf where unbounded
  std::vector<float> high;  // size == dim(); +inf where unbounded

  static BoxSpace unbounded(std::size_t dim);
  static BoxSpace uniform_bounds(std::size_t dim, float low, float high);

  std::size_t dim() const { return low.size(); }
  bool bounded() const;  // every dimension has finite bounds
  bool contains(std::span<const float> x) const;
  // Throws bcpo::Error when low/high differ in size or low > high somewhere.
  void check(const std::string& what) const;
};

}  // namespace bcpo
