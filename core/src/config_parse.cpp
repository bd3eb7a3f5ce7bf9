// YAML text to a ConfigNode (parse_yaml): yaml-cpp's tree converted with the file, line and
// column of every value, within limits on size and nesting, one document per file, no tags, no
// alias cycles, and syntax errors reported at their place (with a hint for tab indentation).
#include "bcpo/config.hpp"

#include <algorithm>
#include <cstddef>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "bcpo/error.hpp"
#include "config_internal.hpp"

namespace bcpo {

namespace config_detail {

std::string too_deep(const std::string& where) {
  return where + ": nested more than " + std::to_string(kMaxConfigDepth) +
         " levels deep; a config nests at most " + std::to_string(kMaxConfigDepth) + " levels";
}

// Levels below `node`: 0 for a scalar, 1 for a list of scalars.
int depth_of(const ConfigNode& node) {
  int deepest = -1;
  if (node.is_sequence()) {
    for (const auto& item : node.items())
      deepest = std::max(deepest, depth_of(item));
  } else if (node.is_map()) {
    for (const auto& e : node.entries())
      deepest = std::max(deepest, depth_of(e.value));
  } else {
    return 0;
  }
  return deepest + 1;
}

}  // namespace config_detail

using config_detail::kMaxConfigDepth;
using config_detail::too_deep;

namespace {

Location at(const std::string& source, const YAML::Mark& mark) {
  if (mark.is_null())
    return Location{source, 0, 0};
  return Location{source, mark.line + 1, mark.column + 1};
}

// A config expands to at most this many values: YAML aliases repeat a node wherever they
// point, so a few hundred bytes of nested aliases could expand to billions.
constexpr std::size_t kMaxConfigValues = 1'000'000;

// A map holds at most this many keys. The real ones hold tens; maps look keys up by a linear
// scan (merges, overrides), so a map of 100k keys would take minutes to read.
constexpr std::size_t kMaxMapKeys = 4096;

// `enclosing` holds the nodes above `node`: an alias inside the node it names ("a: &x [*x]")
// makes the YAML graph a cycle, which would otherwise recurse until the stack ran out.
ConfigNode convert(const YAML::Node& node, const std::string& source, std::size_t& budget,
                   std::vector<YAML::Node>& enclosing) {
  if (static_cast<int>(enclosing.size()) > kMaxConfigDepth)
    throw ConfigError(too_deep(at(source, node.Mark()).str()));
  if (node.IsSequence() || node.IsMap()) {
    for (const YAML::Node& above : enclosing) {
      if (above.is(node)) {
        throw ConfigError(at(source, node.Mark()).str() +
                          ": a YAML alias '*name' stands for a node that contains it (a cycle); "
                          "a config must be a tree");
      }
    }
  }
  enclosing.push_back(node);
  struct Pop {
    std::vector<YAML::Node>& nodes;
    ~Pop() { nodes.pop_back(); }
  } pop{enclosing};
  if (budget == 0) {
    throw ConfigError(source + ": expands to more than " + std::to_string(kMaxConfigValues) +
                      " values (YAML aliases '*name' repeating large nodes?); a config is "
                      "limited to that many");
  }
  --budget;
  const Location where = at(source, node.Mark());
  // yaml-cpp marks untagged nodes "?" (plain) or "!" (quoted); any other tag ("!foo", "!!int")
  // would be dropped without a word, so the value would not be what its author meant.
  if (const std::string& tag = node.Tag(); !tag.empty() && tag != "?" && tag != "!") {
    throw ConfigError(where.str() + ": a YAML tag ('" + tag +
                      "'); config values take no tags: remove it (quote a value to make it a "
                      "string)");
  }
  switch (node.Type()) {
    case YAML::NodeType::Undefined:
    case YAML::NodeType::Null:
      return ConfigNode::null(where);
    case YAML::NodeType::Scalar:
      // yaml-cpp tags quoted scalars "!" and plain ones "?".
      return ConfigNode::scalar(node.Scalar(), where, node.Tag() == "!");
    case YAML::NodeType::Sequence: {
      ConfigNode seq = ConfigNode::sequence(where);
      for (const auto& item : node)
        seq.push_back(convert(item, source, budget, enclosing));
      return seq;
    }
    case YAML::NodeType::Map: {
      if (node.size() > kMaxMapKeys) {
        throw ConfigError(where.str() + ": a map of " + std::to_string(node.size()) +
                          " keys; a config's maps hold at most " + std::to_string(kMaxMapKeys));
      }
      ConfigNode map = ConfigNode::map(where);
      std::unordered_map<std::string, Location> seen;
      for (const auto& kv : node) {
        const Location key_where = at(source, kv.first.Mark());
        if (!kv.first.IsScalar()) {
          throw ConfigError(key_where.str() + ": map keys must be plain names");
        }
        const std::string key = kv.first.Scalar();
        if (const auto [it, inserted] = seen.emplace(key, key_where); !inserted) {
          throw ConfigError(key_where.str() + ": key '" + key + "' appears twice (first at " +
                            it->second.str() + ")");
        }
        map.set(key, convert(kv.second, source, budget, enclosing), key_where);
      }
      return map;
    }
  }
  return ConfigNode::null(where);
}

// Finds what comes after the first document without YAML::LoadAll, which never returns on some
// malformed inputs (",]": yaml-cpp 0.7's parser yields an empty document there without moving on).
// yaml-cpp's Load keeps the first document and drops the rest without a word, so a later document
// with content is refused here; a parser that stops advancing is refused as malformed.
class DocumentContent final : public YAML::EventHandler {
 public:
  bool has_content = false;
  YAML::Mark first_mark = YAML::Mark::null_mark();

  void OnDocumentStart(const YAML::Mark& mark) override { remember(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { remember(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { found(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string&) override {
    found(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    found(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    found(mark);
  }
  void OnMapEnd() override {}

 private:
  void remember(const YAML::Mark& mark) {
    if (first_mark.is_null())
      first_mark = mark;
  }
  void found(const YAML::Mark& mark) {
    if (!has_content)
      first_mark = mark;
    has_content = true;
  }
};

void check_single_document(const std::string& text, const std::string& source_name) {
  std::istringstream stream(text);
  YAML::Parser parser(stream);
  DocumentContent previous;
  if (!parser.HandleNextDocument(previous))
    return;
  // Empty documents ("---" alone) are harmless; a parser stuck on one place yields them forever.
  constexpr int kMaxEmptyDocuments = 64;
  for (int i = 0; i < kMaxEmptyDocuments; ++i) {
    DocumentContent next;
    if (!parser.HandleNextDocument(next))
      return;
    if (next.has_content) {
      throw ConfigError(at(source_name, next.first_mark).str() +
                        ": a second YAML document (after '---' or '...'); a config file is "
                        "one document");
    }
    if (i > 0 && !next.first_mark.is_null() && !previous.first_mark.is_null() &&
        next.first_mark.pos == previous.first_mark.pos) {
      throw ConfigError(at(source_name, next.first_mark).str() +
                        ": malformed YAML: the parser cannot go past this point (a stray ',', "
                        "']' or '}' outside a flow sequence or map?)");
    }
    previous = next;
  }
  throw ConfigError(source_name + ": more than " + std::to_string(kMaxEmptyDocuments) +
                    " empty YAML documents; a config file is one document");
}

}  // namespace

ConfigNode parse_yaml(std::string_view text, const std::string& source_name) {
  try {
    const std::string owned(text);
    check_single_document(owned, source_name);
    const YAML::Node node = YAML::Load(owned);
    std::size_t budget = kMaxConfigValues;
    std::vector<YAML::Node> enclosing;
    return convert(node, source_name, budget, enclosing);
  } catch (const YAML::DeepRecursion& e) {
    // yaml-cpp's own depth guard, far below the stack's end, says only "bad file".
    throw ConfigError(too_deep(at(source_name, e.mark).str()));
  } catch (const YAML::ParserException& e) {
    // yaml-cpp reports a tab in the indentation as some other error: say it.
    std::string hint;
    std::size_t line_start = 0;
    for (int line = 0; line_start <= text.size(); ++line) {
      const std::size_t end = std::min(text.find('\n', line_start), text.size());
      if (line >= e.mark.line - 1 && line <= e.mark.line) {
        const std::string_view content = text.substr(line_start, end - line_start);
        const std::size_t indent = content.find_first_not_of(" \t");
        if (content.substr(0, indent).find('\t') != std::string_view::npos) {
          hint = " (line " + std::to_string(line + 1) +
                 " is indented with a tab; YAML indents with spaces only)";
          break;
        }
      }
      if (line > e.mark.line || end == text.size())
        break;
      line_start = end + 1;
    }
    throw ConfigError(at(source_name, e.mark).str() + ": YAML syntax error: " + e.msg + hint);
  } catch (const YAML::Exception& e) {
    throw ConfigError(at(source_name, e.mark).str() + ": YAML error: " + e.msg);
  }
}

}  // namespace bcpo
