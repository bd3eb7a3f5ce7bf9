// Validation against a schema: validate_section checks a section's keys and values (unknown keys
// with a suggestion, types, ranges, choices, list sizes) and fills in defaults;
// ConfigSchema::problem checks a schema's own defaults the same way.
#include "bcpo/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"
#include "config_internal.hpp"

namespace bcpo {

using config_detail::join_or_none;

namespace {

[[noreturn]] void bad_value(const ConfigNode& value, const std::string& key,
                            const ParamSpec& spec) {
  throw ConfigError(value.location().str() + ": key '" + key + "': expected " + spec.expectation() +
                    ", got " + value.describe());
}

void check_range(double v, const ConfigNode& value, const std::string& key, const ParamSpec& spec) {
  const bool below = spec.min && (spec.min_exclusive ? !(v > *spec.min) : !(v >= *spec.min));
  const bool above = spec.max && (spec.max_exclusive ? !(v < *spec.max) : !(v <= *spec.max));
  if (!std::isfinite(v) || below || above)
    bad_value(value, key, spec);
}

void check_string(const ConfigNode& value, const std::string& key, const ParamSpec& spec) {
  if (!value.is_scalar())
    bad_value(value, key, spec);
  if (spec.choices.empty())
    return;
  if (std::find(spec.choices.begin(), spec.choices.end(), value.text()) != spec.choices.end()) {
    return;
  }
  const std::string close = closest_match(value.text(), spec.choices);
  throw ConfigError(value.location().str() + ": key '" + key + "': '" + value.text() +
                    "' is not one of: " + join_or_none(spec.choices) +
                    (close.empty() ? "" : "; did you mean '" + close + "'?"));
}

void check_scalar(const ConfigNode& value, const std::string& key, const ParamSpec& spec,
                  ParamType type) {
  switch (type) {
    case ParamType::boolean:
      if (!parse_bool(value))
        bad_value(value, key, spec);
      break;
    case ParamType::integer: {
      auto v = parse_integer(value);
      if (!v)
        bad_value(value, key, spec);
      check_range(static_cast<double>(*v), value, key, spec);
      break;
    }
    case ParamType::number: {
      auto v = parse_number(value);
      if (!v)
        bad_value(value, key, spec);
      check_range(*v, value, key, spec);
      break;
    }
    case ParamType::string:
      check_string(value, key, spec);
      break;
    default:
      bad_value(value, key, spec);
  }
}

void check_value(const ConfigNode& value, const std::string& key, const ParamSpec& spec) {
  switch (spec.type) {
    case ParamType::boolean:
    case ParamType::integer:
    case ParamType::number:
    case ParamType::string:
      check_scalar(value, key, spec, spec.type);
      return;
    case ParamType::mapping:
      if (!value.is_map())
        bad_value(value, key, spec);
      return;
    case ParamType::integer_list:
    case ParamType::number_list:
    case ParamType::string_list: {
      if (!value.is_sequence())
        bad_value(value, key, spec);
      const std::size_t n = value.items().size();
      if ((spec.min_items && n < *spec.min_items) || (spec.max_items && n > *spec.max_items)) {
        bad_value(value, key, spec);
      }
      const ParamType item_type = spec.type == ParamType::integer_list  ? ParamType::integer
                                  : spec.type == ParamType::number_list ? ParamType::number
                                                                        : ParamType::string;
      for (std::size_t i = 0; i < n; ++i) {
        const ConfigNode& item = value.items()[i];
        const std::string item_key = key + "[" + std::to_string(i) + "]";
        if (item_type == ParamType::string) {
          check_string(item, item_key, spec);
        } else {
          check_scalar(item, item_key, spec, item_type);
        }
      }
      return;
    }
  }
}

}  // namespace

std::optional<std::string> ConfigSchema::problem(const std::vector<std::string>& reserved) const {
  for (const ParamSpec& spec : params_) {
    if (std::find(reserved.begin(), reserved.end(), spec.key) != reserved.end()) {
      std::string list;
      for (const auto& r : reserved)
        list += (list.empty() ? "" : ", ") + r;
      return "declares key '" + spec.key + "', which the framework owns in this section (" + list +
             ")";
    }
    if (!spec.default_value)
      continue;
    try {
      check_value(*spec.default_value, spec.key, spec);
    } catch (const ConfigError& e) {
      return "declares key '" + spec.key + "' with the default " + spec.default_value->describe() +
             ", which fails its own check: " + e.what();
    }
  }
  return std::nullopt;
}

void validate_section(ConfigNode& section, const std::string& path, const ConfigSchema& schema,
                      const std::string& owner, const std::vector<std::string>& reserved) {
  if (!section.is_map()) {
    throw ConfigError(section.location().str() + ": '" + path + "' must be a map of keys for " +
                      owner + ", got " + section.describe());
  }
  const auto prefixed = [&](const std::string& key) {
    return path.empty() ? key : path + "." + key;
  };
  std::vector<std::string> valid = schema.keys();
  valid.insert(valid.end(), reserved.begin(), reserved.end());
  for (const auto& e : section.entries()) {
    if (std::find(reserved.begin(), reserved.end(), e.key) != reserved.end())
      continue;
    const ParamSpec* spec = schema.find(e.key);
    if (spec == nullptr && schema.other_keys())
      continue;  // the owner hands it on to a schema that checks it
    if (spec == nullptr) {
      const std::string close = closest_match(e.key, valid);
      std::vector<std::string> sorted = valid;
      std::sort(sorted.begin(), sorted.end());
      throw ConfigError(e.key_location.str() + ": unknown key '" + prefixed(e.key) + "' for " +
                        owner + (close.empty() ? "" : "; did you mean '" + close + "'?") +
                        "; valid keys: " + join_or_none(sorted));
    }
    if (e.value.is_null()) {
      throw ConfigError(e.key_location.str() + ": key '" + prefixed(e.key) +
                        "' has no value; expected " + spec->expectation());
    }
    check_value(e.value, prefixed(e.key), *spec);
  }
  for (const auto& spec : schema.params()) {
    if (section.find(spec.key) != nullptr)
      continue;
    if (spec.required) {
      throw ConfigError(section.location().str() + ": missing required key '" + prefixed(spec.key) +
                        "' (" + spec.expectation() + ": " + spec.description + ") for " + owner);
    }
    if (spec.default_value) {
      ConfigNode value = *spec.default_value;
      const Location where{"<default of " + owner + ">", 0, 0};
      value.set_location(where);
      section.set(spec.key, std::move(value), where);
    }
  }
}

}  // namespace bcpo
