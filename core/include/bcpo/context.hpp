#pragma once
// Context features: the hidden physical parameters (masses, lengths, a global mass scale kappa)
// that change an environment's dynamics between episodes. An Env declares its features; a
// ContextSampler draws values for them; an Encoder tries to infer them from observations.
//
// A feature is real-valued or categorical. A categorical feature (the mixture backend's
// `engine`) names its categories; its values are their indices 0, 1, ..., K - 1, its validity
// bounds are [0, K - 1], and its train, ood and extreme ranges are ranges of indices (every
// category in the range belongs to it). Samplers draw it with its category weights restricted to
// the train range (draw_category), the oracle sees its index mapped to [-1, 1] like any other
// feature, and evaluation grids list each category of the range.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bcpo {

// The name of the categorical feature that says which physics engine simulates an episode (the
// mixture backend declares it; evaluation names each grid point's engine by it).
inline constexpr const char* kEngineFeature = "engine";

struct Range {
  double low = 0.0;
  double high = 0.0;
  double width() const { return high - low; }
  bool contains(double x) const { return x >= low && x <= high; }
  bool inside(const Range& outer) const { return low >= outer.low && high <= outer.high; }
  friend bool operator==(const Range&, const Range&) = default;
};

struct ContextFeature {
  std::string name;         // e.g. "pole_mass", "kappa"
  std::string unit;         // e.g. "kg", "m", "" for a scale
  std::string description;  // one line
  double default_value = 1.0;
  Range valid;    // values outside are refused (physically meaningless or unstable)
  Range train;    // the paper's training range (a config may narrow or move it within `valid`)
  Range ood;      // out-of-distribution evaluation range
  Range extreme;  // extreme-variation range
  std::vector<std::string> categories{};   // empty: a real-valued feature
  std::vector<double> category_weights{};  // a categorical's draw weights (empty: equally likely)

  bool categorical() const { return !categories.empty(); }
  // The category name of an index value of a categorical feature, the number otherwise.
  std::string value_text(double value) const;
  // The indices of the categories inside `range` (empty for a real-valued feature).
  std::vector<int> categories_in(const Range& range) const;
  // A categorical feature's probability of `value` under its weights restricted to the train
  // range (0 outside it or for a value that is not an index).
  double category_probability(double value) const;
  // The index of a category name; nullopt for an unknown name.
  std::optional<int> category_index(std::string_view name) const;
};

// The values of every feature of an environment, in the order of its ContextSpace.
struct Context {
  std::vector<double> values;
  friend bool operator==(const Context&, const Context&) = default;
};

// The ordered list of an environment's context features.
class ContextSpace {
 public:
  ContextSpace() = default;
  explicit ContextSpace(std::vector<ContextFeature> features);

  std::size_t size() const { return features_.size(); }
  bool empty() const { return features_.empty(); }
  const std::vector<ContextFeature>& features() const { return features_; }
  const ContextFeature& operator[](std::size_t i) const { return features_[i]; }

  std::optional<std::size_t> find(std::string_view name) const;
  // Like find, but an unknown name throws ContextError listing the known ones.
  std::size_t index_of(std::string_view name) const;

  Context defaults() const;
  // Builds a context from name=value pairs; features not named keep their default.
  Context make(const std::vector<std::pair<std::string, double>>& named) const;
  // Throws ContextError naming the feature, value and bounds when a value is outside `valid`
  // (or not finite), or when the context has the wrong number of values.
  void validate(const Context& context) const;
  // Maps each value to [-1, 1] over the feature's train range (the oracle's z; a categorical's
  // index like a number).
  std::vector<double> normalize(const Context& context) const;
  // The same into size() floats at `out`, without allocating (for per-batch use).
  void normalize_into(const Context& context, float* out) const;
  // "pole_mass=0.1 pole_length=0.5 cart_mass=1" (a categorical by its category name)
  std::string format(const Context& context) const;

 private:
  std::vector<ContextFeature> features_;
};

}  // namespace bcpo
