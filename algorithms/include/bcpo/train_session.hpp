#pragma once
// What `bcpo train` does before the trainer runs, for every caller that trains (the command,
// grid tasks in-process, the Python package): the config read with its overrides (or a run
// folder's config for a resume, with the rules of what a resume may change), the plugins
// resolved, every check of validate_run, and the run folder prepared. Nothing is written
// before all checks passed.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/train_options.hpp"

namespace bcpo {

struct TrainRequest {
  std::string file;  // a config file; "" for the embedded default; a first word with '=' is an
                     // override
  std::vector<std::string> overrides;
  std::string out;     // the run folder ("": runs/<name>/seed<seed>)
  std::string resume;  // a run folder to continue from its checkpoint
  bool overwrite = false;
};

// A config argument as the commands take it: a file; "" for the embedded default; a word with
// '=' is the first override instead (moved to the front of `overrides`).
std::optional<std::filesystem::path> split_config_argument(const std::string& file,
                                                           std::vector<std::string>& overrides);

// The config read with its overrides, its plugins built and every check `bcpo train` makes
// (validate_run) passed; nothing written. `bcpo config check` is this alone.
struct CheckedRun {
  ConfigNode root;  // the resolved config
  std::unique_ptr<Registry> registry;
  RunComponents run;  // declared after the registry: destroyed before its plugins unload
  TrainOptions options;
};
CheckedRun check_run_config(const std::optional<std::filesystem::path>& path,
                            const std::vector<std::string>& overrides);

struct TrainSession {
  ConfigNode root;  // the resolved config
  std::unique_ptr<Registry> registry;
  RunComponents run;  // declared after the registry: destroyed before its plugins unload
  TrainOptions options;
  std::filesystem::path dir;
  bool resuming = false;
  // A plugin found on BCPO_PLUGIN_PATH (or plugin_path) that takes a built-in's name: one line
  // each, for the caller to print.
  std::vector<std::string> shadow_warnings;
};

// Throws bcpo::Error (ConfigError, PluginError) naming what is wrong; --resume's rules: no
// config file, no --out or --overwrite, only train.total_steps and train.threads overridden.
TrainSession open_train_session(const TrainRequest& request);

}  // namespace bcpo
