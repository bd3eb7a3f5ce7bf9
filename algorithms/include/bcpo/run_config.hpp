#pragma once
// A run's configuration: the top-level keys, the trainer's `train:` section, and the resolution
// of every plugin section against the registry.
//
//   name: cartpole_bcpo          # run name: runs/<name>/seed<seed>/
//   seed: 0
//   plugin_path: [plugins/]      # extra plugin folders, relative to the config file
//   defaults: [base.yaml]        # composition (see docs/configs.md)
//   env:     {backend: native, task: cartpole, ...}
//   context: {sampler: uniform, train: {...}, eval: {...}}
//   encoder: {name: kl, ...}
//   agent:   {name: sac, ...}
//   train:   {total_steps: 20000, ...}
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/window_plan.hpp"

namespace bcpo {

// The text of configs/default.yaml, compiled in.
const char* embedded_default_config();

ConfigSchema top_level_schema();

// Loads `file` (or the embedded default when empty), applies the overrides in order, and checks
// the top-level keys and the `train` section, filling in defaults.
ConfigNode load_run_config(const std::optional<std::filesystem::path>& file,
                           const std::vector<std::string>& overrides);

// The config's plugin_path entries, each relative to the file that named it.
std::vector<std::filesystem::path> config_plugin_path(const ConfigNode& root);
// The config with its plugin_path entries made absolute, for the copies a run folder keeps
// (config.yaml, model/config.yaml): read back from there, relative entries would point into
// the run folder.
ConfigNode with_absolute_plugin_path(const ConfigNode& root);

// A plugin a run uses, as the registry found it: what summary.json records and what a warning
// about shadowing names.
struct RunPlugin {
  PluginKind kind = PluginKind::agent;
  std::string section;  // env, context, encoder, agent
  std::string name, version;
  std::filesystem::path library;
};

// Everything a run is made of, built and validated.
struct RunComponents {
  std::shared_ptr<Env> env;
  std::shared_ptr<Env> eval_env;  // a second instance, so evaluation never disturbs training
  ContextSpace context_space;     // the env's features with this run's train/eval ranges
  std::shared_ptr<ContextSampler> sampler;
  std::shared_ptr<Encoder> encoder;  // null when the config has no encoder section
  std::shared_ptr<Agent> agent;      // null when the config has no agent section
  std::vector<RunPlugin> plugins;    // the plugins above, in that order
  // How O_k is taken: encoder.window_start of a window encoder (0 otherwise) and
  // train.window_actions with its probe (the env's action bounds).
  WindowPlan window;
  // The plugin of `kind` the run uses; null if it has none (no encoder section).
  const RunPlugin* plugin(PluginKind kind) const;
};

// Objects already built, for validating many configs (bcpo grid): every section is validated
// against its plugin's schema each time, but an object is built only for a section whose shape
// is new: its validated text (for encoders and agents without their real-valued keys, whose
// ranges the schema checked) and, for encoders and agents, its env and context. A few recent
// objects are kept.
struct ResolveMemo {
  std::map<std::string, std::shared_ptr<Env>> envs;
  std::map<std::string, std::shared_ptr<ContextSampler>> samplers;
  std::map<std::string, std::shared_ptr<Encoder>> encoders;
  std::map<std::string, std::shared_ptr<Agent>> agents;
};

// Validates every plugin section of `root` against its plugin's schema (filling defaults) and
// builds the components, so that a config that resolves here is one a run accepts. With a memo,
// components may be shared with earlier calls (the env and eval_env are then one object): for
// validation only, never for a run.
RunComponents resolve_run(ConfigNode& root, const Registry& registry, ResolveMemo* memo = nullptr);

}  // namespace bcpo
