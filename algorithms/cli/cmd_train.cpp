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
#include "bcpo/train_session.hpp"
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
  TrainSession session =
      open_train_session(TrainRequest{a.file, a.overrides, a.out, a.resume, a.overwrite});
  for (const std::string& warning : session.shadow_warnings)
    fmt::print(stderr, "warning: {}\n", warning);
  const bool resuming = session.resuming;
  const ConfigNode& root = session.root;
  const Registry& registry = *session.registry;
  RunComponents& run = session.run;
  const TrainOptions& options = session.options;
  const std::filesystem::path& dir = session.dir;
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
