#include "bcpo/config.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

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

// ---------------------------------------------------------------------------------------------
// YAML <-> ConfigNode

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

// A config nests at most this deep. Real ones nest four or five levels; the limit keeps every
// recursive walk over a config (merge, emit, destruction) far from the end of the stack.
constexpr int kMaxConfigDepth = 64;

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

// Config files are small: a larger one is a mistake (or /dev/zero), refused before reading.
constexpr std::uintmax_t kMaxConfigBytes = 16u << 20;

// `what` names the file in messages ("config file", "defaults file 'base.yaml'").
std::string read_file(const fs::path& path, const std::string& what) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status))
    throw ConfigError(path.string() + ": " + what + " not found");
  if (fs::is_directory(status))
    throw ConfigError(path.string() + ": " + what + " is a folder, not a config file");
  if (!fs::is_regular_file(status)) {
    throw ConfigError(path.string() + ": " + what +
                      " is not a regular file (a device, pipe or socket); give a YAML file");
  }
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > kMaxConfigBytes) {
    char mib[32];
    std::snprintf(mib, sizeof mib, "%.1f", static_cast<double>(size) / (1 << 20));
    throw ConfigError(path.string() + ": " + what + " is " + mib +
                      " MiB; config files are limited to " + std::to_string(kMaxConfigBytes >> 20) +
                      " MiB");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path.string() + ": cannot read the " + what + ": " + std::strerror(errno));
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

ConfigNode load_composed(const std::string& text, const std::string& source,
                         const fs::path& base_dir, std::vector<fs::path>& stack) {
  ConfigNode root = parse_yaml(text, source);
  if (root.is_null())
    root = ConfigNode::map(Location{source, 0, 0});
  if (!root.is_map()) {
    throw ConfigError(root.location().str() + ": a config must be a map of keys, got " +
                      root.describe());
  }
  const ConfigNode::Entry* defaults = root.find_entry("defaults");
  if (defaults == nullptr)
    return root;

  std::vector<const ConfigNode*> names;
  if (defaults->value.is_scalar()) {
    names.push_back(&defaults->value);
  } else if (defaults->value.is_sequence()) {
    for (const auto& item : defaults->value.items())
      names.push_back(&item);
  } else {
    throw ConfigError(defaults->value.location().str() +
                      ": 'defaults' must be a file name or a list of file names");
  }

  // Each entry reads and merges a file (and its own defaults): thousands of them are a mistake,
  // and slow.
  constexpr std::size_t kMaxDefaults = 64;
  if (names.size() > kMaxDefaults) {
    throw ConfigError(defaults->value.location().str() + ": 'defaults' names " +
                      std::to_string(names.size()) + " files; a config composes at most " +
                      std::to_string(kMaxDefaults));
  }
  ConfigNode composed = ConfigNode::map(root.location());
  for (const ConfigNode* name : names) {
    if (!name->is_scalar()) {
      throw ConfigError(name->location().str() + ": 'defaults' entries must be file names, got " +
                        name->describe());
    }
    fs::path path = base_dir / name->text();
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      throw ConfigError(name->location().str() + ": defaults file '" + name->text() +
                        "' not found (looked for " + path.string() + ")");
    }
    if (!fs::is_regular_file(path, ec)) {
      throw ConfigError(name->location().str() + ": defaults entry '" + name->text() + "' (" +
                        path.string() + ") is " +
                        (fs::is_directory(path, ec) ? "a folder" : "not a regular file") +
                        ", not a config file");
    }
    path = fs::canonical(path);
    if (std::find(stack.begin(), stack.end(), path) != stack.end()) {
      throw ConfigError(name->location().str() + ": defaults cycle: '" + name->text() +
                        "' includes itself");
    }
    stack.push_back(path);
    const std::string text = read_file(path, "defaults file '" + name->text() + "'");
    ConfigNode included = load_composed(text, path.string(), path.parent_path(), stack);
    if (included.entries().empty()) {
      throw ConfigError(name->location().str() + ": defaults file '" + name->text() + "' (" +
                        path.string() + ") has no keys; remove the entry or fill the file");
    }
    merge_config(composed, included);
    stack.pop_back();
  }
  root.erase("defaults");
  merge_config(composed, root);
  return composed;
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

bool valid_key_segment(std::string_view s) {
  if (s.empty())
    return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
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

ConfigNode load_config_file(const fs::path& file) {
  const std::string text = read_file(file, "config file");
  std::vector<fs::path> stack{fs::canonical(file)};
  return load_composed(text, file.string(), fs::absolute(file).parent_path(), stack);
}

ConfigNode load_config_text(std::string_view text, const std::string& source_name,
                            const fs::path& base_dir) {
  std::vector<fs::path> stack;
  return load_composed(std::string(text), source_name, base_dir, stack);
}

namespace {

// Whether a section of `overlay` replaces the section of `base` instead of merging into it: it
// says `_replace_: true`, or it names another plugin (a different `name`) than base does, whose
// keys would not fit it.
bool replaces(const ConfigNode& base, const ConfigNode& overlay) {
  if (const ConfigNode* flag = overlay.find(kReplaceKey)) {
    const std::optional<bool> on = parse_bool(*flag);
    if (!on) {
      throw ConfigError(flag->location().str() + ": key '" + std::string(kReplaceKey) +
                        "': expected true or false, got " + flag->describe());
    }
    return *on;
  }
  const ConfigNode* old_name = base.find("name");
  const ConfigNode* new_name = overlay.find("name");
  return old_name != nullptr && new_name != nullptr && old_name->is_scalar() &&
         new_name->is_scalar() && old_name->text() != new_name->text();
}

ConfigNode without_replace_key(ConfigNode map) {
  map.erase(std::string(kReplaceKey));
  return map;
}

void merge_into(ConfigNode& base, const ConfigNode& overlay, int depth) {
  if (base.is_map() && overlay.is_map()) {
    if (depth > 0 && replaces(base, overlay)) {
      base = without_replace_key(overlay);
      return;
    }
    for (const auto& e : overlay.entries()) {
      ConfigNode* existing = base.find(e.key);
      if (existing != nullptr && existing->is_map() && e.value.is_map()) {
        merge_into(*existing, e.value, depth + 1);
      } else if (e.value.is_map() && e.value.find(kReplaceKey) != nullptr) {
        base.set(e.key, without_replace_key(e.value), e.key_location);
      } else {
        base.set(e.key, e.value, e.key_location);
      }
    }
    return;
  }
  base = overlay.is_map() ? without_replace_key(overlay) : overlay;
}

}  // namespace

void merge_config(ConfigNode& base, const ConfigNode& overlay) {
  merge_into(base, overlay, 0);
}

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

std::string to_yaml(const ConfigNode& node) {
  YAML::Emitter out;
  emit(out, node);
  return std::string(out.c_str()) + "\n";
}

// ---------------------------------------------------------------------------------------------
// Scalar conversions

std::optional<bool> parse_bool(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  std::string t = node.text();
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "true" || t == "yes" || t == "on")
    return true;
  if (t == "false" || t == "no" || t == "off")
    return false;
  return std::nullopt;
}

std::optional<double> parse_number(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  std::string t = node.text();
  if (t.empty())
    return std::nullopt;
  std::string lower = t;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const double inf = std::numeric_limits<double>::infinity();
  if (lower == ".inf" || lower == "+.inf")
    return inf;
  if (lower == "-.inf")
    return -inf;
  if (lower == ".nan")
    return std::numeric_limits<double>::quiet_NaN();
  const char* begin = t.data();
  const char* end = t.data() + t.size();
  if (*begin == '+')
    ++begin;
  double value = 0.0;
  auto [ptr, ec] = std::from_chars(begin, end, value, std::chars_format::general);
  if (ec != std::errc() || ptr != end)
    return std::nullopt;
  return value;
}

std::optional<std::int64_t> parse_integer(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  const std::string& t = node.text();
  const char* begin = t.data();
  const char* end = t.data() + t.size();
  if (begin != end && *begin == '+')
    ++begin;
  std::int64_t value = 0;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc() && ptr == end)
    return value;
  // Budgets are often written 1e6: accept a number in exponent form that is a whole number.
  if (auto d = parse_number(node);
      d && std::isfinite(*d) && std::floor(*d) == *d && std::fabs(*d) < 9.0e18) {
    return static_cast<std::int64_t>(*d);
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Suggestions

namespace {
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items)
    out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "(none)" : out;
}
}  // namespace

std::string closest_match(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  // A plausible typo: a third of the word's letters, at least 2 for short words.
  const std::size_t allowed = std::max<std::size_t>(2, word.size() / 3);
  if (best.empty() || best_distance > allowed)
    return "";
  return best;
}

// ---------------------------------------------------------------------------------------------
// Schemas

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
    out = (type == ParamType::string ? "one of: " : out + " from: ") + join(choices);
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
                    "' is not one of: " + join(spec.choices) +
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
                        "; valid keys: " + join(sorted));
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

// ---------------------------------------------------------------------------------------------
// ConfigSection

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
