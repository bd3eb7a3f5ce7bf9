// Command-line overrides (apply_override): "a.b.c=value" split into a dotted key and a YAML
// value, the value relocated to the override, and set into the tree (intermediate maps made,
// a renamed plugin's section cleared).
#include "bcpo/config.hpp"

#include <algorithm>
#include <cctype>
#include <cstddef>
#include <functional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"
#include "config_internal.hpp"

namespace bcpo {

namespace {

bool valid_key_segment(std::string_view s) {
  if (s.empty())
    return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

}  // namespace

using config_detail::depth_of;
using config_detail::kMaxConfigDepth;
using config_detail::too_deep;
using config_detail::without_replace_key;

void apply_override(ConfigNode& root, std::string_view assignment) {
  const std::string text(assignment);
  // Every node of the value carries this name: a long override is named by its start.
  constexpr std::size_t kQuotedLength = 160;
  const std::string source =
      "command-line override '" +
      (text.size() <= kQuotedLength ? text : text.substr(0, kQuotedLength) + "...") + "'";
  const auto eq = text.find('=');
  if (eq == std::string::npos) {
    throw ConfigError(source + ": expected key=value (for example agent.lr=1e-3)");
  }
  const std::string dotted = text.substr(0, eq);
  std::vector<std::string> segments;
  std::stringstream parts(dotted);
  for (std::string seg; std::getline(parts, seg, '.');)
    segments.push_back(seg);
  if (segments.empty() ||
      !std::all_of(segments.begin(), segments.end(),
                   [](const auto& s) { return valid_key_segment(s); }) ||
      dotted.back() == '.') {
    throw ConfigError(
        source + ": '" +
        (dotted.size() <= kQuotedLength ? dotted : dotted.substr(0, kQuotedLength) + "...") +
        "' is not a dotted key such as agent.lr");
  }
  if (segments.front() == "defaults") {
    throw ConfigError(source + ": 'defaults' cannot be overridden; compose in a config file");
  }
  ConfigNode value = parse_yaml(text.substr(eq + 1), source);
  // The key's levels and the value's: checked before anything is copied or built.
  if (static_cast<int>(segments.size()) + depth_of(value) > kMaxConfigDepth)
    throw ConfigError(too_deep(source));
  // Every node of the value points at the override, not at a line of a file.
  const Location where{source, 0, 0};
  std::function<void(ConfigNode&)> relocate = [&](ConfigNode& n) {
    n.set_location(where);
    if (n.is_sequence()) {
      ConfigNode seq = ConfigNode::sequence(where);
      for (auto item : n.items()) {
        relocate(item);
        seq.push_back(std::move(item));
      }
      n = std::move(seq);
    } else if (n.is_map()) {
      ConfigNode map = ConfigNode::map(where);
      for (auto e : n.entries()) {
        relocate(e.value);
        map.set(e.key, std::move(e.value), where);
      }
      n = std::move(map);
    }
  };
  relocate(value);

  if (!root.is_map())
    root = ConfigNode::map(where);
  ConfigNode* node = &root;
  std::string walked;
  for (std::size_t i = 0; i + 1 < segments.size(); ++i) {
    walked += (walked.empty() ? "" : ".") + segments[i];
    ConfigNode* child = node->find(segments[i]);
    if (child == nullptr) {
      child = &node->set(segments[i], ConfigNode::map(where), where);
    } else if (!child->is_map()) {
      throw ConfigError(source + ": '" + walked + "' is " + child->describe() + " (set at " +
                        child->location().str() + "), not a section with keys");
    }
    node = child;
  }
  // `encoder.name=dr` over a kl encoder: the section now names another plugin, whose keys the
  // old ones would not fit (as when a file's section names another plugin).
  if (segments.size() >= 2 && segments.back() == "name" && value.is_scalar()) {
    const ConfigNode* old_name = node->find("name");
    if (old_name != nullptr && old_name->is_scalar() && old_name->text() != value.text())
      *node = ConfigNode::map(node->location());
  }
  if (value.is_map())
    value = without_replace_key(std::move(value));
  node->set(segments.back(), std::move(value), where);
}

}  // namespace bcpo
