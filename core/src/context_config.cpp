#include "bcpo/context_config.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "bcpo/error.hpp"

namespace bcpo {

namespace {

std::string bounds_text(const Range& r) {
  std::ostringstream out;
  out << "[" << r.low << ", " << r.high << "]";
  return out.str();
}

// A number, or the index of a category name for a categorical feature.
std::optional<double> parse_bound(const ConfigNode& value, const ContextFeature& feature,
                                  const std::string& key) {
  if (auto v = parse_number(value))
    return v;
  if (!feature.categorical() || !value.is_scalar())
    return std::nullopt;
  if (auto i = feature.category_index(value.text()))
    return static_cast<double>(*i);
  std::string known;
  for (const auto& c : feature.categories)
    known += (known.empty() ? "" : ", ") + c;
  const std::string close = closest_match(value.text(), feature.categories);
  throw ConfigError(value.location().str() + ": key '" + key + "': unknown category '" +
                    value.text() + "' of '" + feature.name + "'" +
                    (close.empty() ? "" : "; did you mean '" + close + "'?") +
                    " Categories: " + known);
}

Range parse_range(const ConfigNode& value, const ContextFeature& feature, const std::string& key) {
  const auto fail = [&](const std::string& why) -> Range {
    throw ConfigError(value.location().str() + ": key '" + key + "': " + why);
  };
  const std::string expected = feature.categorical()
                                   ? "a category, [first, last] or a list of categories"
                                   : "a number or [low, high]";
  Range r;
  if (value.is_scalar()) {
    auto v = parse_bound(value, feature, key);
    if (!v || !std::isfinite(*v))
      return fail("expected " + expected + ", got " + value.describe());
    r = Range{*v, *v};
  } else if (feature.categorical() && value.is_sequence() && !value.items().empty() &&
             !(value.items().size() == 2 && parse_number(value.items()[0]) &&
               parse_number(value.items()[1]))) {
    // A list of categories names the contiguous run of indices from its lowest to its highest;
    // a gap would silently include the categories between, so it is refused.
    std::vector<double> indices;
    for (const auto& item : value.items()) {
      auto v = parse_bound(item, feature, key);
      if (!v)
        return fail("expected " + expected + ", got " + item.describe());
      indices.push_back(*v);
    }
    std::sort(indices.begin(), indices.end());
    for (std::size_t i = 1; i < indices.size(); ++i) {
      if (indices[i] - indices[i - 1] > 1) {
        return fail("the categories must be adjacent in the feature's order (" + [&] {
          std::string all;
          for (const auto& c : feature.categories)
            all += (all.empty() ? "" : ", ") + c;
          return all;
        }() + ")");
      }
    }
    r = Range{indices.front(), indices.back()};
  } else {
    if (!value.is_sequence() || value.items().size() != 2)
      return fail("expected " + expected + ", got " + value.describe());
    auto low = parse_bound(value.items()[0], feature, key);
    auto high = parse_bound(value.items()[1], feature, key);
    if (!low || !high || !std::isfinite(*low) || !std::isfinite(*high))
      return fail("expected two finite numbers [low, high]");
    if (*low > *high)
      return fail("low " + value.items()[0].text() + " is above high " + value.items()[1].text());
    r = Range{*low, *high};
  }
  if (feature.categorical() && (r.low != std::floor(r.low) || r.high != std::floor(r.high)))
    return fail("the bounds of a categorical feature's range must be category indices");
  return r;
}

void apply_ranges(std::vector<ContextFeature>& features, const ConfigNode& ranges,
                  const std::string& path, bool train) {
  if (!ranges.is_map()) {
    throw ConfigError(ranges.location().str() + ": '" + path +
                      "' must map feature names to [low, high], got " + ranges.describe());
  }
  std::vector<std::string> names;
  for (const auto& f : features)
    names.push_back(f.name);
  for (const auto& e : ranges.entries()) {
    auto it = std::find_if(features.begin(), features.end(),
                           [&](const ContextFeature& f) { return f.name == e.key; });
    const std::string key = path + "." + e.key;
    if (it == features.end()) {
      const std::string close = closest_match(e.key, names);
      std::string known;
      for (const auto& n : names)
        known += (known.empty() ? "" : ", ") + n;
      throw ConfigError(e.key_location.str() + ": unknown context feature '" + key + "'" +
                        (close.empty() ? "" : "; did you mean '" + close + "'?") +
                        " This environment's features: " + (known.empty() ? "(none)" : known));
    }
    const Range r = parse_range(e.value, *it, key);
    if (!r.inside(it->valid)) {
      throw ConfigError(e.value.location().str() + ": key '" + key + "': range " + bounds_text(r) +
                        " is outside the validity bounds " + bounds_text(it->valid) + " of '" +
                        it->name + "'");
    }
    (train ? it->train : it->ood) = r;
  }
}

}  // namespace

ContextSpace configure_context_space(const ContextSpace& env_space, const ConfigNode& context,
                                     const std::string& path) {
  std::vector<ContextFeature> features = env_space.features();
  if (context.is_map()) {
    if (const ConfigNode* train = context.find("train"))
      apply_ranges(features, *train, path + ".train", true);
    if (const ConfigNode* eval = context.find("eval"))
      apply_ranges(features, *eval, path + ".eval", false);
  }
  return ContextSpace(std::move(features));
}

}  // namespace bcpo
