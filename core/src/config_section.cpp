// ConfigSection: the typed, read-only view of a validated section that plugin factories read,
// each failure naming the key's place and dotted path.
#include "bcpo/config.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"

namespace bcpo {

ConfigSection::ConfigSection(const ConfigNode& node, std::string path)
    : node_(&node), path_(std::move(path)) {}

bool ConfigSection::has(std::string_view key) const {
  const ConfigNode* n = node_->find(key);
  return n != nullptr && !n->is_null();
}

Location ConfigSection::location(std::string_view key) const {
  if (const auto* e = node_->find_entry(key))
    return e->value.location();
  return node_->location();
}

void ConfigSection::fail(std::string_view key, const std::string& message) const {
  const std::string full = path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  throw ConfigError(location(key).str() + ": key '" + full + "': " + message);
}

const ConfigNode& ConfigSection::require(std::string_view key) const {
  const ConfigNode* n = node_->find(key);
  if (n == nullptr || n->is_null())
    fail(key, "is not set");
  return *n;
}

bool ConfigSection::boolean(std::string_view key) const {
  auto v = parse_bool(require(key));
  if (!v)
    fail(key, "expected true or false, got " + require(key).describe());
  return *v;
}

std::int64_t ConfigSection::integer(std::string_view key) const {
  auto v = parse_integer(require(key));
  if (!v)
    fail(key, "expected an integer, got " + require(key).describe());
  return *v;
}

int ConfigSection::count(std::string_view key) const {
  const std::int64_t v = integer(key);
  if (v > std::numeric_limits<int>::max() || v < std::numeric_limits<int>::min()) {
    fail(key, std::to_string(v) + " is out of range: at most " +
                  std::to_string(std::numeric_limits<int>::max()));
  }
  return static_cast<int>(v);
}

double ConfigSection::number(std::string_view key) const {
  auto v = parse_number(require(key));
  if (!v)
    fail(key, "expected a number, got " + require(key).describe());
  return *v;
}

std::string ConfigSection::string(std::string_view key) const {
  const ConfigNode& n = require(key);
  if (!n.is_scalar())
    fail(key, "expected a string, got " + n.describe());
  return n.text();
}

std::vector<std::int64_t> ConfigSection::integers(std::string_view key) const {
  const ConfigNode& n = require(key);
  if (!n.is_sequence())
    fail(key, "expected a list of integers, got " + n.describe());
  std::vector<std::int64_t> out;
  for (const auto& item : n.items()) {
    auto v = parse_integer(item);
    if (!v)
      fail(key, "expected a list of integers, got item " + item.describe());
    out.push_back(*v);
  }
  return out;
}

std::vector<double> ConfigSection::numbers(std::string_view key) const {
  const ConfigNode& n = require(key);
  if (!n.is_sequence())
    fail(key, "expected a list of numbers, got " + n.describe());
  std::vector<double> out;
  for (const auto& item : n.items()) {
    auto v = parse_number(item);
    if (!v)
      fail(key, "expected a list of numbers, got item " + item.describe());
    out.push_back(*v);
  }
  return out;
}

std::vector<std::string> ConfigSection::strings(std::string_view key) const {
  const ConfigNode& n = require(key);
  if (!n.is_sequence())
    fail(key, "expected a list of strings, got " + n.describe());
  std::vector<std::string> out;
  for (const auto& item : n.items()) {
    if (!item.is_scalar())
      fail(key, "expected a list of strings, got item " + item.describe());
    out.push_back(item.text());
  }
  return out;
}

ConfigSection ConfigSection::section(std::string_view key) const {
  const ConfigNode& n = require(key);
  if (!n.is_map())
    fail(key, "expected a map of keys, got " + n.describe());
  return ConfigSection(n, path_.empty() ? std::string(key) : path_ + "." + std::string(key));
}

}  // namespace bcpo
