#include "bcpo/train_session.hpp"

#include <optional>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/run_folder.hpp"

namespace bcpo {

namespace fs = std::filesystem;

TrainSession open_train_session(const TrainRequest& a) {
  std::vector<std::string> all = a.overrides;
  std::optional<fs::path> path;
  if (!a.file.empty() && a.file.find('=') != std::string::npos) {
    all.insert(all.begin(), a.file);
  } else if (!a.file.empty()) {
    path = a.file;
  }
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
  s.root = load_run_config(path, all);
  s.registry =
      std::make_unique<Registry>(Registry::default_search_path(config_plugin_path(s.root)));
  s.run = resolve_run(s.root, *s.registry);
  s.options = validate_run(s.root, s.run);  // before anything is written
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
