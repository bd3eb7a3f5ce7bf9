// bcpo train [CONFIG] [key=value ...] [--out DIR] [--overwrite] [--quiet]
// bcpo train --resume RUN_DIR [train.total_steps=N] [--quiet]
// The progress goes to stderr (an updating line on a terminal), the results to stdout. SIGINT or
// SIGTERM: the run finishes its episode, writes a checkpoint and exits with 128 + the signal.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/trainer.hpp"
#include "command.hpp"
#include "output.hpp"
#include "train_command.hpp"

namespace bcpo::cli {
namespace {

std::atomic<int> stop_signal{0};

extern "C" void on_stop_signal(int signal) {
  if (stop_signal.load() != 0)
    std::_Exit(128 + signal);  // a second signal: stop now, without a checkpoint
  stop_signal.store(signal);
}

}  // namespace

int train(const TrainArgs& a) {
  namespace fs = std::filesystem;
  std::vector<std::string> all = a.overrides;
  std::optional<fs::path> path;
  if (!a.file.empty() && a.file.find('=') != std::string::npos) {
    all.insert(all.begin(), a.file);
  } else if (!a.file.empty()) {
    path = a.file;
  }
  const bool resuming = !a.resume.empty();
  if (resuming) {
    if (path)
      throw Error("--resume takes the run folder, not a config file ('" + path->string() + "')");
    if (!a.out.empty() || a.overwrite)
      throw Error("--resume continues in its own folder: --out and --overwrite do not apply");
    for (const auto& o : all) {
      // The thread count changes no result (bit-identical), so it may differ on resume.
      if (o.rfind("train.total_steps=", 0) != 0 && o.rfind("train.threads=", 0) != 0) {
        throw Error("--resume: override '" + o +
                    "' would change the run; only train.total_steps (and train.threads) may "
                    "change on resume");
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
  ConfigNode root = load_run_config(path, all);
  const Registry registry(Registry::default_search_path(config_plugin_path(root)));
  RunComponents run = resolve_run(root, registry);
  const TrainOptions options = validate_run(root, run);  // before anything is written
  // A plugin on BCPO_PLUGIN_PATH (or plugin_path) that takes a built-in's name replaces it:
  // said here too, not only by `bcpo plugins`.
  for (const RunPlugin& used : run.plugins) {
    for (const PluginRecord& hidden : registry.shadowed()) {
      if (hidden.entry.kind == used.kind && hidden.entry.name == used.name) {
        fmt::print(stderr, "warning: {} '{}' comes from {}; it shadows the one in {}\n",
                   to_string(used.kind), used.name, used.library.string(),
                   hidden.library_path.string());
      }
    }
  }
  const fs::path dir =
      resuming
          ? fs::path(a.resume)
          : prepare_run_dir(root, a.out.empty() ? std::nullopt : std::optional<fs::path>(a.out),
                            a.overwrite);
  const RunDirLock lock(dir);  // one writer per run folder
  // On a terminal, one progress line rewritten in place (events print above it); in a log file
  // (CI, clusters), a plain line every train.log_every_seconds.
  const bool terminal = ::isatty(STDERR_FILENO) == 1;
  auto line_open = std::make_shared<bool>(false);
  std::function<void(const std::string&)> log;
  if (!a.quiet) {
    log = [terminal, line_open](const std::string& line) {
      if (terminal && *line_open) {
        fmt::print(stderr, "\r\033[K");
        *line_open = false;
      }
      fmt::print(stderr, "{}\n", line);
    };
  }
  Trainer trainer(root, run, dir, log, &registry);
  if (resuming) {
    trainer.resume(checkpoint_path(dir));
    if (log)
      log(fmt::format("resuming {} from its checkpoint", dir.string()));
  }
  if (!a.quiet && terminal) {
    trainer.set_progress(
        [line_open](const TrainProgress& p) {
          fmt::print(stderr, "\r\033[K{}", format_progress(p));
          std::fflush(stderr);
          *line_open = true;
        },
        0.5);
  }
  trainer.set_stop_flag(&stop_signal);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  TrainSummary summary;
  try {
    summary = trainer.run();
  } catch (...) {
    // Copied while the plugins that may have thrown are still loaded.
    rethrow_as_core_error();
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (*line_open)
    fmt::print(stderr, "\n");
  if (summary.interrupted) {
    fmt::print("run folder: {}\ninterrupted_at_step: {}\n", dir.string(), summary.total_steps);
    return 128 + stop_signal.load();
  }
  if (!summary.grid.points.empty()) {
    fmt::print("evaluation over the context grid ({} episodes per point):\n",
               options.eval_grid_episodes);
    print_grid_table(run.context_space, summary.grid);
  }
  fmt::print("run folder: {}\nfinal_eval_return: {:.2f}\n", dir.string(),
             summary.final_evaluation.mean());
  if (summary.final_evaluation.step != summary.total_steps) {
    fmt::print(
        "final_policy_step: {} (train.final_policy: best; the last policy's evaluation "
        "return: {:.2f})\n",
        summary.final_evaluation.step, summary.evaluations.back().mean());
  }
  if (!summary.grid.points.empty()) {
    fmt::print("in_dist_return: {}\nood_return: {}\n", format_return(summary.in_dist_return),
               format_return(summary.ood_return));
  }
  fmt::print("wall_seconds: {:.1f}\n", summary.wall_seconds);
  std::string phases;
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i) {
    if (summary.phase_seconds[i] >= 0.05)
      phases += fmt::format("{}{} {:.1f}", phases.empty() ? "" : ", ", kTrainPhaseNames[i],
                            summary.phase_seconds[i]);
  }
  fmt::print("phase_seconds: {}\n", phases);
  return 0;
}

namespace {

const RegisterCommand command{
    "train", "Train an agent from a config (the embedded default when none is given)",
    [](CLI::App& app) -> Action {
      auto a = std::make_shared<TrainArgs>();
      app.add_option("config", a->file, "Config file (YAML)")->check(config_file_name());
      app.add_option("overrides", a->overrides, "Dotted overrides such as agent.lr=1e-3");
      const CLI::Validator folder(
          [](const std::string& value) {
            return value.empty() ? std::string("an empty folder name; give a folder") : "";
          },
          "FOLDER");
      app.add_option("--out", a->out, "Run folder (default runs/<name>/seed<seed>)")->check(folder);
      app.add_option("--resume", a->resume,
                     "Continue the run in this folder from its checkpoint (only "
                     "train.total_steps=N may be overridden)")
          ->check(folder);
      app.add_flag("--overwrite", a->overwrite, "Replace a run already in the folder");
      app.add_flag("--quiet", a->quiet, "No progress lines");
      return [a]() -> int { return train(*a); };
    }};

}  // namespace
}  // namespace bcpo::cli
