// Declaring schemas: ParamSpec's bounds, choices and the text of what it expects, and
// ConfigSchema's typed declarations with their defaults (checked in config_validate.cpp).
#include "bcpo/config.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/text.hpp"
#include "config_internal.hpp"

namespace bcpo {

namespace config_detail {

std::string join_or_none(const std::vector<std::string>& items) {
  return items.empty() ? "(none)" : bcpo::join(items);
}

}  // namespace config_detail

using config_detail::join_or_none;

ParamSpec& ParamSpec::at_least(double v) {
  min = v;
  min_exclusive = false;
  return *this;
}
ParamSpec& ParamSpec::greater_than(double v) {
  min = v;
  min_exclusive = true;
  return *this;
}
ParamSpec& ParamSpec::at_most(double v) {
  max = v;
  max_exclusive = false;
  return *this;
}
ParamSpec& ParamSpec::less_than(double v) {
  max = v;
  max_exclusive = true;
  return *this;
}
ParamSpec& ParamSpec::one_of(std::vector<std::string> values) {
  choices = std::move(values);
  return *this;
}
ParamSpec& ParamSpec::items(std::size_t at_least_items, std::size_t at_most_items) {
  min_items = at_least_items;
  max_items = at_most_items;
  return *this;
}
ParamSpec& ParamSpec::make_required() {
  required = true;
  default_value.reset();
  return *this;
}

namespace {
std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string range_text(const ParamSpec& p) {
  if (p.min && p.max) {
    return std::string(" in ") + (p.min_exclusive ? "(" : "[") + number_text(*p.min) + ", " +
           number_text(*p.max) + (p.max_exclusive ? ")" : "]");
  }
  if (p.min)
    return std::string(p.min_exclusive ? " > " : " >= ") + number_text(*p.min);
  if (p.max)
    return std::string(p.max_exclusive ? " < " : " <= ") + number_text(*p.max);
  return "";
}

const char* type_text(ParamType type) {
  switch (type) {
    case ParamType::boolean:
      return "a boolean (true or false)";
    case ParamType::integer:
      return "an integer";
    case ParamType::number:
      return "a number";
    case ParamType::string:
      return "a string";
    case ParamType::integer_list:
      return "a list of integers";
    case ParamType::number_list:
      return "a list of numbers";
    case ParamType::string_list:
      return "a list of strings";
    case ParamType::mapping:
      return "a map of keys";
  }
  return "a value";
}
}  // namespace

std::string ParamSpec::expectation() const {
  std::string out = type_text(type);
  if (!choices.empty())
    out = (type == ParamType::string ? "one of: " : out + " from: ") + join_or_none(choices);
  const bool list = type == ParamType::integer_list || type == ParamType::number_list ||
                    type == ParamType::string_list;
  if (list && (min || max))
    out += " each" + range_text(*this);
  if (!list)
    out += range_text(*this);
  if (list && min_items && max_items) {
    out += *min_items == *max_items ? " of exactly " + std::to_string(*min_items) + " items"
                                    : " of " + std::to_string(*min_items) + " to " +
                                          std::to_string(*max_items) + " items";
  } else if (list && min_items) {
    out += " of at least " + std::to_string(*min_items) + " items";
  }
  return out;
}

ParamSpec& ConfigSchema::add(ParamSpec spec) {
  for (const auto& p : params_) {
    if (p.key == spec.key)
      throw Error("config schema declares key '" + spec.key + "' twice");
  }
  params_.push_back(std::move(spec));
  return params_.back();
}

namespace {
const Location kDefaultLocation{"<default>", 0, 0};

ParamSpec make_spec(std::string key, ParamType type, std::string description,
                    std::optional<ConfigNode> default_value) {
  ParamSpec spec;
  spec.key = std::move(key);
  spec.type = type;
  spec.description = std::move(description);
  spec.default_value = std::move(default_value);
  return spec;
}

std::string format_number(double v) {
  if (std::isinf(v))
    return v > 0 ? ".inf" : "-.inf";
  // The shortest text that reads back as the same double (0.99, not 0.98999999999999999).
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return ec == std::errc() ? std::string(buffer, end) : std::to_string(v);
}

template <typename T, typename F>
ConfigNode list_node(const std::vector<T>& values, F&& to_text) {
  ConfigNode seq = ConfigNode::sequence(kDefaultLocation);
  for (const auto& v : values)
    seq.push_back(ConfigNode::scalar(to_text(v), kDefaultLocation));
  return seq;
}
}  // namespace

ParamSpec& ConfigSchema::boolean(std::string key, bool default_value, std::string description) {
  return add(make_spec(std::move(key), ParamType::boolean, std::move(description),
                       ConfigNode::scalar(default_value ? "true" : "false", kDefaultLocation)));
}
ParamSpec& ConfigSchema::integer(std::string key, std::int64_t default_value,
                                 std::string description) {
  return add(make_spec(std::move(key), ParamType::integer, std::move(description),
                       ConfigNode::scalar(std::to_string(default_value), kDefaultLocation)));
}
ParamSpec& ConfigSchema::number(std::string key, double default_value, std::string description) {
  return add(make_spec(std::move(key), ParamType::number, std::move(description),
                       ConfigNode::scalar(format_number(default_value), kDefaultLocation)));
}
ParamSpec& ConfigSchema::string(std::string key, std::string default_value,
                                std::string description) {
  return add(make_spec(std::move(key), ParamType::string, std::move(description),
                       ConfigNode::scalar(std::move(default_value), kDefaultLocation, true)));
}
ParamSpec& ConfigSchema::integers(std::string key, std::vector<std::int64_t> default_value,
                                  std::string description) {
  return add(make_spec(std::move(key), ParamType::integer_list, std::move(description),
                       list_node(default_value, [](std::int64_t v) { return std::to_string(v); })));
}
ParamSpec& ConfigSchema::numbers(std::string key, std::vector<double> default_value,
                                 std::string description) {
  return add(make_spec(std::move(key), ParamType::number_list, std::move(description),
                       list_node(default_value, format_number)));
}
ParamSpec& ConfigSchema::strings(std::string key, std::vector<std::string> default_value,
                                 std::string description) {
  ConfigNode seq = ConfigNode::sequence(kDefaultLocation);
  for (auto& v : default_value)
    seq.push_back(ConfigNode::scalar(v, kDefaultLocation, true));
  return add(
      make_spec(std::move(key), ParamType::string_list, std::move(description), std::move(seq)));
}
ParamSpec& ConfigSchema::optional(std::string key, ParamType type, std::string description) {
  return add(make_spec(std::move(key), type, std::move(description), std::nullopt));
}

const ParamSpec* ConfigSchema::find(std::string_view key) const {
  for (const auto& p : params_) {
    if (p.key == key)
      return &p;
  }
  return nullptr;
}

std::vector<std::string> ConfigSchema::keys() const {
  std::vector<std::string> out;
  for (const auto& p : params_)
    out.push_back(p.key);
  return out;
}

}  // namespace bcpo
