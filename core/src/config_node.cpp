// The config tree: Location (where a value came from) and ConfigNode (null, scalar, sequence or
// map in file order), with its lookups, edits and short descriptions for messages.
#include "bcpo/config.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"

namespace bcpo {

std::string Location::str() const {
  std::string out = file;
  if (line > 0) {
    out += ':' + std::to_string(line);
    if (column > 0)
      out += ':' + std::to_string(column);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// ConfigNode

ConfigNode ConfigNode::null(Location where) {
  ConfigNode n;
  n.kind_ = Kind::null;
  n.location_ = std::move(where);
  return n;
}

ConfigNode ConfigNode::scalar(std::string text, Location where, bool quoted) {
  ConfigNode n;
  n.kind_ = Kind::scalar;
  n.text_ = std::move(text);
  n.quoted_ = quoted;
  n.location_ = std::move(where);
  return n;
}

ConfigNode ConfigNode::sequence(Location where) {
  ConfigNode n;
  n.kind_ = Kind::sequence;
  n.location_ = std::move(where);
  return n;
}

ConfigNode ConfigNode::map(Location where) {
  ConfigNode n;
  n.kind_ = Kind::map;
  n.location_ = std::move(where);
  return n;
}

void ConfigNode::push_back(ConfigNode item) {
  if (kind_ != Kind::sequence)
    throw Error("ConfigNode::push_back on a non-sequence");
  items_.push_back(std::move(item));
}

const ConfigNode::Entry* ConfigNode::find_entry(std::string_view key) const {
  for (const auto& e : entries_) {
    if (e.key == key)
      return &e;
  }
  return nullptr;
}

const ConfigNode* ConfigNode::find(std::string_view key) const {
  const Entry* e = find_entry(key);
  return e ? &e->value : nullptr;
}

ConfigNode* ConfigNode::find(std::string_view key) {
  for (auto& e : entries_) {
    if (e.key == key)
      return &e.value;
  }
  return nullptr;
}

ConfigNode& ConfigNode::set(std::string key, ConfigNode value, Location key_location) {
  if (kind_ != Kind::map)
    throw Error("ConfigNode::set on a non-map");
  for (auto& e : entries_) {
    if (e.key == key) {
      e.value = std::move(value);
      e.key_location = std::move(key_location);
      return e.value;
    }
  }
  entries_.push_back(Entry{std::move(key), std::move(key_location), std::move(value)});
  return entries_.back().value;
}

bool ConfigNode::erase(std::string_view key) {
  auto it =
      std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == key; });
  if (it == entries_.end())
    return false;
  entries_.erase(it);
  return true;
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  for (const auto& e : entries_)
    out.push_back(e.key);
  return out;
}

std::string ConfigNode::describe() const {
  switch (kind_) {
    case Kind::null:
      return "no value (null)";
    case Kind::scalar:
      return quoted_ ? "\"" + text_ + "\"" : text_;
    case Kind::sequence:
      return "a list of " + std::to_string(items_.size()) + " item" +
             (items_.size() == 1 ? "" : "s");
    case Kind::map:
      return "a map";
  }
  return "?";
}

}  // namespace bcpo
