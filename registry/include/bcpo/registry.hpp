#pragma once
// Finds, loads, version-checks and instantiates plugins by name.
//
// Search order (earlier folders shadow later ones; the same name twice in one folder is an
// error): BCPO_PLUGIN_PATH (colon-separated), `plugin_path:` of the config, the installed plugin
// folder (<prefix>/lib/bcpo/plugins beside the running bcpo), and, only for a bcpo that is not
// installed, the build tree's plugin folder. Every file named bcpo_*.so in those folders is a
// plugin library. Loading is strict: a library that cannot be loaded, lacks the entry symbol,
// was built against another plugin API, or declares a name twice makes the Registry constructor
// throw PluginError naming the file and the problem (every problem found, not just the first).
//
// Objects made by a plugin keep its library loaded for as long as they live, so a Registry may
// be destroyed before them.
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bcpo/plugin.hpp"

namespace bcpo {

struct SearchDir {
  std::filesystem::path path;
  std::string origin;  // "BCPO_PLUGIN_PATH", "config plugin_path", "installed", "build tree", ...
};

// Why `file` cannot be a plugin, read from the file without loading it: not a 64-bit ELF
// library, truncated (its tables or loadable segments past its end), or without the entry
// symbol in its dynamic symbol table. nullopt when it may be loaded. The registry asks this
// before dlopen, which would run the library's initializers (or touch pages past a cut file).
std::optional<std::string> plugin_file_problem(const std::filesystem::path& file);

class PluginLibrary;  // a loaded shared object, kept alive by shared_ptr

struct PluginRecord {
  std::shared_ptr<const PluginLibrary> library;  // first member: destroyed last
  PluginEntry entry;
  std::filesystem::path library_path;
  std::filesystem::path search_dir;
};

class Registry {
 public:
  explicit Registry(std::vector<SearchDir> search_path);
  Registry(std::initializer_list<SearchDir> search_path)
      : Registry(std::vector<SearchDir>(search_path)) {}

  // BCPO_PLUGIN_PATH, then `config_plugin_path` (already absolute or relative to the working
  // directory), then the installed folder (beside the program's prefix, else beside this
  // library's, for a host such as python3) or, failing that, the build tree.
  static std::vector<SearchDir> default_search_path(
      const std::vector<std::filesystem::path>& config_plugin_path = {});

  const std::vector<SearchDir>& search_path() const { return search_path_; }
  const std::vector<PluginRecord>& plugins() const { return plugins_; }
  std::vector<const PluginRecord*> plugins(PluginKind kind) const;
  // Plugins hidden by one of the same kind and name in an earlier folder.
  const std::vector<PluginRecord>& shadowed() const { return shadowed_; }

  const PluginRecord* try_find(PluginKind kind, std::string_view name) const;
  // Throws PluginError naming the kind, the name, the folders searched and the available names,
  // with the closest one as a suggestion.
  const PluginRecord& find(PluginKind kind, std::string_view name) const;

  // The key of a config section that names its plugin: env.backend, agent.name, encoder.name,
  // context.sampler, render.name.
  static const char* name_key(PluginKind kind);
  // Keys of that section that belong to the framework, not to the plugin.
  static std::vector<std::string> reserved_keys(PluginKind kind);

  // Looks up the plugin named by `section` (the map at dotted `path`), validates the section
  // against the plugin's schema (ConfigError with file:line on any problem) and fills in its
  // defaults.
  const PluginRecord& resolve(PluginKind kind, ConfigNode& section, const std::string& path) const;

  // resolve() then the factory. A factory that throws gives a PluginError naming the plugin and
  // its library (a ConfigError raised by the factory stays a ConfigError).
  std::shared_ptr<Env> make_env(ConfigNode& section, const std::string& path = "env") const;
  std::shared_ptr<Agent> make_agent(ConfigNode& section, const AgentArgs& args,
                                    const std::string& path = "agent") const;
  std::shared_ptr<Encoder> make_encoder(ConfigNode& section, const EncoderArgs& args,
                                        const std::string& path = "encoder") const;
  std::shared_ptr<ContextSampler> make_context_sampler(ConfigNode& section, const SamplerArgs& args,
                                                       const std::string& path = "context") const;
  // A renderer for args.task; `section` names its plugin in `name` (e.g. {name: mujoco}).
  std::shared_ptr<Renderer> make_renderer(ConfigNode& section, const RendererArgs& args,
                                          const std::string& path = "render") const;

 private:
  std::vector<SearchDir> search_path_;
  std::vector<PluginRecord> plugins_;
  std::vector<PluginRecord> shadowed_;
};

}  // namespace bcpo
