// A ConfigNode back to YAML text (to_yaml): flat lists in flow style, and string scalars quoted
// where they would otherwise read back as a number, a boolean or null.
#include "bcpo/config.hpp"

#include <algorithm>
#include <string>
#include <string_view>

#include <yaml-cpp/yaml.h>

namespace bcpo {

namespace {

// Whether a string scalar must be quoted to read back as a string (not a number, bool or null).
bool needs_quotes(const std::string& text) {
  if (text.empty())
    return true;
  const ConfigNode plain = ConfigNode::scalar(text, Location{});
  if (parse_bool(plain) || parse_number(plain))
    return true;
  static const char* const nulls[] = {"~", "null", "Null", "NULL"};
  for (const char* n : nulls) {
    if (text == n)
      return true;
  }
  const bool special_start =
      std::string_view("-?:,[]{}#&*!|>'\"%@`").find(text.front()) != std::string_view::npos;
  const bool special_inside = text.find(": ") != std::string::npos ||
                              text.find(" #") != std::string::npos || text.back() == ' ' ||
                              text.front() == ' ';
  return special_start || special_inside;
}

void emit(YAML::Emitter& out, const ConfigNode& node) {
  switch (node.kind()) {
    case ConfigNode::Kind::null:
      out << YAML::Null;
      break;
    case ConfigNode::Kind::scalar:
      if (node.quoted() && needs_quotes(node.text())) {
        out << YAML::DoubleQuoted << node.text();
      } else {
        out << node.text();
      }
      break;
    case ConfigNode::Kind::sequence: {
      const bool flat =
          std::all_of(node.items().begin(), node.items().end(),
                      [](const ConfigNode& n) { return !n.is_map() && !n.is_sequence(); });
      if (flat)
        out << YAML::Flow;
      out << YAML::BeginSeq;
      for (const auto& item : node.items())
        emit(out, item);
      out << YAML::EndSeq;
      break;
    }
    case ConfigNode::Kind::map:
      out << YAML::BeginMap;
      for (const auto& e : node.entries()) {
        out << YAML::Key << e.key << YAML::Value;
        emit(out, e.value);
      }
      out << YAML::EndMap;
      break;
  }
}

}  // namespace

std::string to_yaml(const ConfigNode& node) {
  YAML::Emitter out;
  emit(out, node);
  return std::string(out.c_str()) + "\n";
}

}  // namespace bcpo
