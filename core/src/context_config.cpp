#include "bcpo/context_config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "bcpo/error.hpp"

namespace bcpo {

namespace {

std::string bounds_text(const Range& r) {
  std::ostringstream out;
  out << "[" << r.low << ", " << r.high << "]";
  return out.str();
}

Range parse_range(const ConfigNode& value, const std::string& key) {
  const auto fail = [&](const std::string& why) -> Range {
    throw ConfigError(value.location().str() + ": key '" + key + "': " + why);
  };
  if (value.is_scalar()) {
    auto v = parse_number(value);
    if (!v || !std::isfinite(*v))
      return fail("expected a number or [low, high], got " + value.describe());
    return Range{*v, *v};
  }
  if (!value.is_sequence() || value.items().size() != 2) {
    return fail("expected [low, high] or a single number, got " + value.describe());
  }
  auto low = parse_number(value.items()[0]);
  auto high = parse_number(value.items()[1]);
  if (!low || !high || !std::isfinite(*low) || !std::isfinite(*high)) {
    return fail("expected two finite numbers [low, high]");
  }
  if (*low > *high)
    return fail("low " + value.items()[0].text() + " is above high " + value.items()[1].text());
  return Range{*low, *high};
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
    const Range r = parse_range(e.value, key);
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
