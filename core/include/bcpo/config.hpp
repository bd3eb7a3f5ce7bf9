#pragma once
// Configuration: YAML files read into a tree that remembers where every value came from (file,
// line, column, or the command-line override that set it), composed with `defaults:`, overridden
// with dotted `key=value` assignments, and validated strictly against declared schemas. Every
// error names the place and the key, and suggests the closest valid key.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bcpo {

struct Location {
  std::string file;  // a path, or "command line" for overrides, or "<defaults of X>"
  int line = 0;      // 1-based; 0 when unknown
  int column = 0;    // 1-based; 0 when unknown
  // "file:line:column", "file:line" or "file"
  std::string str() const;
};

class ConfigNode {
 public:
  enum class Kind { null, scalar, sequence, map };
  struct Entry;

  ConfigNode() = default;
  static ConfigNode null(Location where);
  static ConfigNode scalar(std::string text, Location where, bool quoted = false);
  static ConfigNode sequence(Location where);
  static ConfigNode map(Location where);

  Kind kind() const { return kind_; }
  bool is_null() const { return kind_ == Kind::null; }
  bool is_scalar() const { return kind_ == Kind::scalar; }
  bool is_sequence() const { return kind_ == Kind::sequence; }
  bool is_map() const { return kind_ == Kind::map; }
  const Location& location() const { return location_; }
  void set_location(Location where) { location_ = std::move(where); }

  // Scalars. `quoted` is true for a quoted YAML scalar ('1' is then a string, not a number).
  const std::string& text() const { return text_; }
  bool quoted() const { return quoted_; }

  // Sequences.
  const std::vector<ConfigNode>& items() const { return items_; }
  void push_back(ConfigNode item);

  // Maps, in file order.
  const std::vector<Entry>& entries() const { return entries_; }
  const ConfigNode* find(std::string_view key) const;
  ConfigNode* find(std::string_view key);
  const Entry* find_entry(std::string_view key) const;
  // Inserts or replaces; returns the stored value.
  ConfigNode& set(std::string key, ConfigNode value, Location key_location);
  bool erase(std::string_view key);
  std::vector<std::string> keys() const;

  // A short rendering for messages: the scalar text, "a map", "a list of 3 items", "null".
  std::string describe() const;

 private:
  Kind kind_ = Kind::null;
  Location location_;
  std::string text_;
  bool quoted_ = false;
  std::vector<ConfigNode> items_;
  std::vector<Entry> entries_;
};

struct ConfigNode::Entry {
  std::string key;
  Location key_location;
  ConfigNode value;
};

// Parsing and composition. Errors are ConfigError with the file and line.
ConfigNode parse_yaml(std::string_view text, const std::string& source_name);
// Reads a config file and resolves its `defaults: [a.yaml, ...]` (paths relative to the file):
// the defaults are merged in order, then the file itself on top. Maps merge key by key; scalars
// and lists replace; a section replaces instead of merging when it says `_replace_: true` or
// names another plugin (a different `name`) than the section below it. Cycles and missing files
// are errors naming the including file and line.
ConfigNode load_config_file(const std::filesystem::path& file);
// The same for text that is not in a file (an embedded default); `base_dir` resolves defaults.
ConfigNode load_config_text(std::string_view text, const std::string& source_name,
                            const std::filesystem::path& base_dir);
// The key that makes a section replace the one below it: `encoder: {_replace_: true, ...}`.
inline constexpr const char* kReplaceKey = "_replace_";
void merge_config(ConfigNode& base, const ConfigNode& overlay);
// Applies "a.b.c=value" (value parsed as YAML). Creates missing intermediate maps; a path through
// a non-map, or a malformed assignment, is a ConfigError naming the override. Setting a section's
// `name` to another plugin (`encoder.name=dr` over kl) drops the section's other keys; a map
// value replaces the section (`'encoder={name: dr}'`).
void apply_override(ConfigNode& root, std::string_view assignment);
std::string to_yaml(const ConfigNode& node);

// Scalar conversions used by validation and by ConfigSection (nullopt when the text is not one).
std::optional<bool> parse_bool(const ConfigNode& node);
std::optional<std::int64_t> parse_integer(const ConfigNode& node);
std::optional<double> parse_number(const ConfigNode& node);

// The closest candidate by edit distance, or "" when none is plausibly a typo of `word`.
std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

// ---------------------------------------------------------------------------------------------
// Schemas: the keys a section accepts, their types, defaults and ranges.

enum class ParamType {
  boolean,
  integer,
  number,
  string,
  integer_list,
  number_list,
  string_list,
  mapping,  // a free-form map the owner validates itself
};

struct ParamSpec {
  std::string key;
  ParamType type = ParamType::number;
  std::string description;
  std::optional<ConfigNode> default_value;  // absent: required, or optional without a default
  bool required = false;
  std::optional<double> min;  // for numbers, integers and every item of a numeric list
  std::optional<double> max;
  bool min_exclusive = false;
  bool max_exclusive = false;
  std::vector<std::string> choices;  // for strings (and each item of a string list)
  std::optional<std::size_t> min_items;
  std::optional<std::size_t> max_items;

  ParamSpec& at_least(double v);
  ParamSpec& greater_than(double v);
  ParamSpec& at_most(double v);
  ParamSpec& less_than(double v);
  ParamSpec& one_of(std::vector<std::string> values);
  ParamSpec& items(std::size_t at_least, std::size_t at_most);
  ParamSpec& make_required();
  // "an integer >= 1", "a number in (0, 1]", "one of: relu, gelu", "a list of numbers"
  std::string expectation() const;
};

class ConfigSchema {
 public:
  ParamSpec& boolean(std::string key, bool default_value, std::string description);
  ParamSpec& integer(std::string key, std::int64_t default_value, std::string description);
  ParamSpec& number(std::string key, double default_value, std::string description);
  ParamSpec& string(std::string key, std::string default_value, std::string description);
  ParamSpec& integers(std::string key, std::vector<std::int64_t> default_value,
                      std::string description);
  ParamSpec& numbers(std::string key, std::vector<double> default_value, std::string description);
  ParamSpec& strings(std::string key, std::vector<std::string> default_value,
                     std::string description);
  // A key without a default (call make_required() to demand it).
  ParamSpec& optional(std::string key, ParamType type, std::string description);

  const std::vector<ParamSpec>& params() const { return params_; }
  const ParamSpec* find(std::string_view key) const;
  std::vector<std::string> keys() const;
  // What is wrong with the schema itself, or nullopt: a key the framework owns (`reserved`:
  // the section's plugin-name key, a sampler's train/eval), or a default that fails its own
  // bounds or choices (every run would fail later, at a resume or an eval of its config).
  std::optional<std::string> problem(const std::vector<std::string>& reserved) const;

  // Accepts keys the schema does not declare, for an owner that hands them on to a schema that
  // checks them (the mixture backend passes them to each of its backends). `description` says
  // where they go, for listings.
  void accept_other_keys(std::string description) { other_keys_ = std::move(description); }
  const std::optional<std::string>& other_keys() const { return other_keys_; }

 private:
  ParamSpec& add(ParamSpec spec);
  std::vector<ParamSpec> params_;
  std::optional<std::string> other_keys_;
};

// Checks the map `section`, found at dotted `path` (e.g. "agent"), against `schema`; `owner`
// names who declared the keys in messages (e.g. "agent plugin 'sac'"). Keys in `reserved` belong
// to the caller (e.g. `name`) and are skipped. Then fills in the defaults of absent keys, so the
// resolved config records every value a run used.
void validate_section(ConfigNode& section, const std::string& path, const ConfigSchema& schema,
                      const std::string& owner, const std::vector<std::string>& reserved = {});

// Typed, read-only view of a validated section, handed to plugin factories.
class ConfigSection {
 public:
  ConfigSection(const ConfigNode& node, std::string path);

  const ConfigNode& node() const { return *node_; }
  const std::string& path() const { return path_; }
  bool has(std::string_view key) const;
  Location location(std::string_view key) const;

  bool boolean(std::string_view key) const;
  std::int64_t integer(std::string_view key) const;
  // An integer that must fit an int (a size or a count): a larger one fails naming the key,
  // where a cast would silently wrap (2^32 updates per step became 0).
  int count(std::string_view key) const;
  double number(std::string_view key) const;
  std::string string(std::string_view key) const;
  std::vector<std::int64_t> integers(std::string_view key) const;
  std::vector<double> numbers(std::string_view key) const;
  std::vector<std::string> strings(std::string_view key) const;
  ConfigSection section(std::string_view key) const;

  // Throws ConfigError "file:line:col: key 'path.key': message".
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;

 private:
  const ConfigNode& require(std::string_view key) const;
  const ConfigNode* node_;
  std::string path_;
};

}  // namespace bcpo
