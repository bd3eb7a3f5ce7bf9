// Reading config files and composing them: load_config_file / load_config_text resolve
// `defaults:` (nested, relative to the including file, cycles and missing files refused), and
// merge_config lays one config over another (maps merge, a `_replace_` or renamed section
// replaces).
#include "bcpo/config.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "bcpo/error.hpp"
#include "config_internal.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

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

}  // namespace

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

namespace config_detail {

ConfigNode without_replace_key(ConfigNode map) {
  map.erase(std::string(kReplaceKey));
  return map;
}

}  // namespace config_detail

namespace {

using config_detail::without_replace_key;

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

}  // namespace bcpo
