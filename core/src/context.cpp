#include "bcpo/context.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "bcpo/context_sampler.hpp"
#include "bcpo/error.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

namespace {

bool is_index(double x) {
  return std::isfinite(x) && x == std::floor(x);
}

bool integral(const Range& r) {
  return is_index(r.low) && is_index(r.high);
}

void check_categorical(const ContextFeature& f) {
  const double last = static_cast<double>(f.categories.size()) - 1.0;
  const auto fail = [&](const std::string& why) {
    throw Error("categorical context feature '" + f.name + "': " + why);
  };
  if (f.valid != Range{0.0, last})
    fail("the validity bounds must be [0, " + std::to_string(f.categories.size() - 1) + "]");
  if (!integral(f.train) || !integral(f.ood) || !integral(f.extreme) || !is_index(f.default_value))
    fail("the default and the ranges must be category indices");
  for (std::size_t i = 0; i < f.categories.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (f.categories[i] == f.categories[j])
        fail("category '" + f.categories[i] + "' is listed twice");
    }
  }
  if (f.category_weights.empty())
    return;
  if (f.category_weights.size() != f.categories.size()) {
    fail(std::to_string(f.category_weights.size()) + " weights for " +
         std::to_string(f.categories.size()) + " categories");
  }
  for (double w : f.category_weights) {
    if (!std::isfinite(w) || w < 0)
      fail("weights must be finite and >= 0");
  }
  double in_train = 0;
  for (int i : f.categories_in(f.train))
    in_train += f.category_weights[static_cast<std::size_t>(i)];
  if (!(in_train > 0))
    fail("the categories of the train range all have weight 0");
}

}  // namespace

std::string ContextFeature::value_text(double value) const {
  if (categorical() && is_index(value) && value >= 0 &&
      value < static_cast<double>(categories.size()))
    return categories[static_cast<std::size_t>(value)];
  std::ostringstream out;
  out << value;
  return out.str();
}

std::vector<int> ContextFeature::categories_in(const Range& range) const {
  std::vector<int> out;
  for (std::size_t i = 0; i < categories.size(); ++i) {
    if (range.contains(static_cast<double>(i)))
      out.push_back(static_cast<int>(i));
  }
  return out;
}

namespace {

// The first and last category index inside a categorical's train range (its bounds are indices:
// the constructor checks it), and the weight of one category (1 without weights).
std::pair<int, int> train_categories(const ContextFeature& f) {
  const int last = static_cast<int>(f.categories.size()) - 1;
  return {std::max(0, static_cast<int>(f.train.low)),
          std::min(last, static_cast<int>(f.train.high))};
}

double weight_of(const ContextFeature& f, int i) {
  return f.category_weights.empty() ? 1.0 : f.category_weights[static_cast<std::size_t>(i)];
}

double train_weight(const ContextFeature& f) {
  const auto [first, last] = train_categories(f);
  double total = 0;
  for (int i = first; i <= last; ++i)
    total += weight_of(f, i);
  return total;
}

}  // namespace

double ContextFeature::category_probability(double value) const {
  if (!categorical() || !is_index(value) || !train.contains(value) || value < 0 ||
      value >= static_cast<double>(categories.size()))
    return 0.0;
  return weight_of(*this, static_cast<int>(value)) / train_weight(*this);
}

std::optional<int> ContextFeature::category_index(std::string_view name) const {
  for (std::size_t i = 0; i < categories.size(); ++i) {
    if (categories[i] == name)
      return static_cast<int>(i);
  }
  return std::nullopt;
}

ContextSpace::ContextSpace(std::vector<ContextFeature> features) : features_(std::move(features)) {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const auto& f = features_[i];
    for (std::size_t j = 0; j < i; ++j) {
      if (features_[j].name == f.name)
        throw Error("context feature '" + f.name + "' declared twice");
    }
    const auto ordered = [](const Range& r) { return r.low <= r.high; };
    if (!ordered(f.valid) || !ordered(f.train) || !ordered(f.ood) || !ordered(f.extreme) ||
        !f.valid.contains(f.default_value) || !f.train.inside(f.valid) || !f.ood.inside(f.valid) ||
        !f.extreme.inside(f.valid)) {
      throw Error("context feature '" + f.name +
                  "': the default and the train, ood and extreme ranges must be ordered and lie "
                  "inside the validity bounds");
    }
    if (f.categorical())
      check_categorical(f);
    else if (!f.category_weights.empty())
      throw Error("context feature '" + f.name + "' has category weights but no categories");
  }
}

std::optional<std::size_t> ContextSpace::find(std::string_view name) const {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    if (features_[i].name == name)
      return i;
  }
  return std::nullopt;
}

std::size_t ContextSpace::index_of(std::string_view name) const {
  if (auto i = find(name))
    return *i;
  std::string known;
  for (const auto& f : features_)
    known += (known.empty() ? "" : ", ") + f.name;
  throw ContextError("unknown context feature '" + std::string(name) +
                     "'; known features: " + (known.empty() ? "(none)" : known));
}

Context ContextSpace::defaults() const {
  Context c;
  c.values.reserve(features_.size());
  for (const auto& f : features_)
    c.values.push_back(f.default_value);
  return c;
}

Context ContextSpace::make(const std::vector<std::pair<std::string, double>>& named) const {
  Context c = defaults();
  for (const auto& [name, value] : named)
    c.values[index_of(name)] = value;
  validate(c);
  return c;
}

void ContextSpace::validate(const Context& context) const {
  if (context.values.size() != features_.size()) {
    throw ContextError("context has " + std::to_string(context.values.size()) +
                       " values, the environment has " + std::to_string(features_.size()) +
                       " context features");
  }
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const auto& f = features_[i];
    const double v = context.values[i];
    if (!std::isfinite(v) || !f.valid.contains(v)) {
      std::ostringstream msg;
      msg << "context feature '" << f.name << "' = " << v << " is outside its validity bounds ["
          << f.valid.low << ", " << f.valid.high << "]";
      throw ContextError(msg.str());
    }
    if (f.categorical() && !is_index(v)) {
      std::ostringstream msg;
      msg << "context feature '" << f.name << "' = " << v
          << " is not a category index (0: " << f.categories.front() << " ... "
          << f.categories.size() - 1 << ": " << f.categories.back() << ")";
      throw ContextError(msg.str());
    }
  }
}

std::vector<double> ContextSpace::normalize(const Context& context) const {
  std::vector<double> out(features_.size(), 0.0);
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const Range& r = features_[i].train;
    // A fixed feature carries no information: map it to 0.
    out[i] = r.width() > 0 ? 2.0 * (context.values[i] - r.low) / r.width() - 1.0 : 0.0;
  }
  return out;
}

void ContextSpace::normalize_into(const Context& context, float* out) const {
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const Range& r = features_[i].train;
    out[i] = static_cast<float>(r.width() > 0 ? 2.0 * (context.values[i] - r.low) / r.width() - 1.0
                                              : 0.0);
  }
}

std::string ContextSpace::format(const Context& context) const {
  std::ostringstream out;
  for (std::size_t i = 0; i < features_.size() && i < context.values.size(); ++i) {
    if (i > 0)
      out << ' ';
    out << features_[i].name << '=' << features_[i].value_text(context.values[i]);
  }
  return out.str();
}

double draw_category(const ContextFeature& feature, Rng& rng) {
  const auto [first, last] = train_categories(feature);
  if (!feature.categorical() || first > last)
    throw ContextError("context feature '" + feature.name + "' has no category to draw");
  // Inverse CDF over the weights; rounding past the end falls on the last category with weight.
  const double target = rng.uniform() * train_weight(feature);
  double acc = 0;
  int chosen = first;
  for (int i = first; i <= last; ++i) {
    if (weight_of(feature, i) <= 0)
      continue;
    chosen = i;
    acc += weight_of(feature, i);
    if (target < acc)
      break;
  }
  return chosen;
}

}  // namespace bcpo
