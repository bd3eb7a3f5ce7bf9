#include "bcpo/train_session.hpp"

#include <optional>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/run_folder.hpp"

namespace bcpo {

namespace fs = std::filesystem;

std::optional<fs::path> split_config_argument(const std::string& file,
                                              std::vector<std::string>& overrides) {
  if (file.empty())
    return std::nullopt;
  if (file.find('=') != std::string::npos) {
    overrides.insert(overrides.begin(), file);
    return std::nullopt;
  }
  return fs::path(file);
}

CheckedRun check_run_config(const std::optional<fs::path>& path,
                            const std::vector<std::string>& overrides) {
  CheckedRun c;
  c.root = load_run_config(path, overrides);
  c.registry =
      std::make_unique<Registry>(Registry::default_search_path(config_plugin_path(c.root)));
  c.run = resolve_run(c.root, *c.registry);
  c.options = validate_run(c.root, c.run);
  return c;
}

TrainSession open_train_session(const TrainRequest& a) {
  std::vector<std::string> all = a.overrides;
  std::optional<fs::path> path = split_config_argument(a.file, all);
  TrainSession s;
  s.resuming = !a.resume.empty();
  if (s.resuming) {
    if (path)
      throw Error("--resume takes the run folder, not a config file ('" + path->string() + "')");
    if (!a.out.empty() || a.overwrite)
      throw Error("--resume continues in its own folder: --out and --overwrite do not apply");
    for (const auto& o : all) {
      // Neither the thread count nor the TensorBoard log changes a result (bit-identical).
      if (o.rfind("train.total_steps=", 0) != 0 && o.rfind("train.threads=", 0) != 0 &&
          o.rfind("train.tensorboard=", 0) != 0) {
        throw Error("--resume: override '" + o +
                    "' would change the run; only train.total_steps (and train.threads, "
                    "train.tensorboard) may change on resume");
      }
    }
    path = fs::path(a.resume) / "config.yaml";
    if (!fs::exists(*path))
      throw Error(a.resume + ": not a run folder (no config.yaml)");
    // A run begun before a train key existed goes on with the value it was trained with, not
    // the key's default (which could change its numerics).
    if (const std::optional<std::string> saved = read_text_file(*path)) {
      for (const LaterTrainKey& later : later_train_keys()) {
        if (!resolved_config_has_train_key(*saved, later.key))
          all.push_back(fmt::format("train.{}={}", later.key, later.value_before));
      }
    }
  }
  CheckedRun checked = check_run_config(path, all);  // before anything is written
  s.root = std::move(checked.root);
  s.registry = std::move(checked.registry);
  s.run = std::move(checked.run);
  s.options = checked.options;
  for (const RunPlugin& used : s.run.plugins) {
    for (const PluginRecord& hidden : s.registry->shadowed()) {
      if (hidden.entry.kind == used.kind && hidden.entry.name == used.name) {
        s.shadow_warnings.push_back(
            fmt::format("{} '{}' comes from {}; it shadows the one in {}", to_string(used.kind),
                        used.name, used.library.string(), hidden.library_path.string()));
      }
    }
  }
  s.dir = s.resuming ? fs::path(a.resume)
                     : prepare_run_dir(
                           s.root, a.out.empty() ? std::nullopt : std::optional<fs::path>(a.out),
                           a.overwrite);
  return s;
}

}  // namespace bcpo
