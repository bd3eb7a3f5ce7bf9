// bcpo grid GRID.yaml [--dry-run] [--jobs N]: expand an ablation grid, validate every run's
// resolved config, write grid.json and run what is not done (the local launcher: N `bcpo grid
// run-task` processes at a time). Re-running skips finished runs, resumes interrupted ones from
// their checkpoints and retries failed ones up to max_retries. Ctrl-C (or SIGTERM) stops the
// workers at their next episode with a checkpoint.
// With launcher slurm, `bcpo grid` submits job arrays instead (grid_slurm.hpp) and returns.
// bcpo grid status DIR: each run's state (and the scheduler's). bcpo grid cancel DIR: cancels a
// slurm grid's arrays. bcpo grid run-task DIR --index I: one run (what a launcher's worker or a
// scheduler's array task executes).
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <memory>
#include <thread>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/grid.hpp"
#include "bcpo/parallel.hpp"
#include "bcpo/process.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/trainer.hpp"
#include "command.hpp"
#include "grid_slurm.hpp"
#include "train_command.hpp"

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

// Resolves runs as `bcpo train` would, with one registry per plugin search path.
class GridResolver {
 public:
  ConfigNode resolve(const GridRun& run) {
    try {
      ConfigNode root = load_run_config(run.config, run.train_overrides());
      const auto search = Registry::default_search_path(config_plugin_path(root));
      std::string key;
      for (const auto& d : search)
        key += d.path.string() + "\n";
      auto& registry = registries_[key];
      if (!registry)
        registry = std::make_unique<Registry>(search);
      const RunComponents components = resolve_run(root, *registry, &memos_[key]);
      validate_run(root, components);
      return root;
    } catch (const ConfigError& e) {
      throw ConfigError(fmt::format("{} (grid cell {}, run {})", e.what(), run.cell, run.index));
    } catch (const std::exception& e) {
      throw Error(fmt::format("{} (grid cell {}, run {})", e.what(), run.cell, run.index));
    }
  }

 private:
  std::map<std::string, std::unique_ptr<Registry>> registries_;
  std::map<std::string, ResolveMemo> memos_;  // per registry
};

// Validates one run per cell and gives every run its config fingerprint.
void validate(Grid& grid) {
  GridResolver resolver;
  for (std::size_t c = 0; c < grid.cell_first_run.size(); ++c) {
    const std::size_t first = grid.cell_first_run[c];
    const std::size_t end =
        c + 1 < grid.cell_first_run.size() ? grid.cell_first_run[c + 1] : grid.runs.size();
    ConfigNode resolved = resolver.resolve(grid.runs[first]);
    resolved.erase("seed");  // the runs of a cell differ by their seed only
    // Results do not depend on the thread count: a grid resumed on another machine (whose
    // default differs) or with another count is the same grid.
    // Keys added later leave the fingerprint at their default: a grid begun before they existed
    // keeps its fingerprints (its begun runs resume with the value they started with).
    if (ConfigNode* train = resolved.find("train")) {
      train->erase("threads");
      for (const LaterTrainKey& later : later_train_keys()) {
        if (const ConfigNode* value = train->find(later.key);
            value != nullptr && value->is_scalar() && value->text() == later.default_value)
          train->erase(later.key);
      }
    }
    const std::string cell = to_yaml(resolved);
    for (std::size_t i = first; i < end; ++i)
      grid.runs[i].config_hash = config_fingerprint(cell, grid.runs[i].seed);
  }
}

// A started run whose config the grid file would now change is refused.
void check_unchanged(const Grid& grid) {
  std::error_code ec;
  if (!fs::exists(grid.out / "grid.json", ec))
    return;
  const Grid old = read_grid_json(grid.out);
  std::map<fs::path, std::string> hashes;
  for (const auto& r : old.runs)
    hashes[r.folder] = r.config_hash;
  for (const GridRun& r : grid.runs) {
    const auto it = hashes.find(r.folder);
    const bool started =
        fs::exists(r.folder / "config.yaml", ec) || fs::exists(r.folder / "checkpoint.bcpo", ec);
    if (it != hashes.end() && started && !it->second.empty() && it->second != r.config_hash) {
      throw Error(fmt::format(
          "{}: run {} ({}) already started with another config; the grid file would change it. "
          "Restore the grid file, or move the run folder away to run it anew",
          grid.file.string(), r.index, r.folder.string()));
    }
  }
}

std::string duration_text(double seconds) {
  const auto s = static_cast<long long>(seconds + 0.5);
  if (s >= 3600)
    return fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60);
  if (s >= 60)
    return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}s", s);
}

std::atomic<int> launcher_signal{0};
extern "C" void on_launcher_signal(int signal) {
  launcher_signal.store(signal);
}

pid_t spawn_task(const Grid& grid, const GridRun& run, int threads) {
  // A process group of its own: a Ctrl-C at the terminal reaches the launcher only, which
  // sends each worker one SIGTERM (a second signal would stop a trainer without a checkpoint).
  return start_process(
      "/proc/self/exe",
      {"bcpo", "grid", "run-task", grid.out.string(), "--index", std::to_string(run.index),
       "--stop-with-parent", std::to_string(::getpid()), "--threads", std::to_string(threads)},
      true, fmt::format("grid: a worker for run {}", run.index));
}

int launch_local(const Grid& grid, int jobs) {
  // Parallel runs share the cores: each gets its share as train.threads (results do not depend
  // on it), so that `jobs` runs of 2 threads never fight over 2 cores.
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = std::clamp(cores / jobs, 1, kMaxRunThreads);
  const GridProgress progress = grid_progress(grid);
  std::deque<std::size_t> queue(progress.to_run.begin(), progress.to_run.end());
  int done = progress.done, failed = progress.failed_for_good;
  const std::size_t total = grid.runs.size();
  fmt::print(stderr, "grid {}: {} runs, {} done, {} to run, {} failed for good; {} at a time\n",
             grid.name, total, done, queue.size(), failed, jobs);
  if (queue.empty())
    return failed > 0 ? 1 : 0;

  launcher_signal.store(0);
  std::signal(SIGINT, on_launcher_signal);
  std::signal(SIGTERM, on_launcher_signal);
  const bool terminal = ::isatty(STDERR_FILENO) == 1;
  std::map<pid_t, std::pair<std::size_t, std::chrono::steady_clock::time_point>> running;
  std::vector<std::size_t> failed_runs;
  double finished_seconds = 0;
  int finished = 0;
  bool stopping = false;
  auto last_line = std::chrono::steady_clock::now() - std::chrono::hours(1);
  const auto status_line = [&](bool force) {
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_line).count();
    if (!force && since < (terminal ? 1.0 : 30.0))
      return;
    last_line = now;
    std::string eta = "?";
    if (finished > 0) {
      const double per_run = finished_seconds / finished;
      const double left =
          static_cast<double>(queue.size() + running.size()) * per_run / static_cast<double>(jobs);
      eta = duration_text(left);
    }
    const std::string line =
        fmt::format("grid {}: {}/{} done, {} running, {} failed, {} pending, ETA {}", grid.name,
                    done, total, running.size(), failed, queue.size(), eta);
    if (terminal)
      fmt::print(stderr, "\r\033[K{}", line);
    else
      fmt::print(stderr, "{}\n", line);
    std::fflush(stderr);
  };
  while (true) {
    if (launcher_signal.load() != 0 && !stopping) {
      stopping = true;
      for (const auto& [pid, what] : running)
        ::kill(pid, SIGTERM);
      if (terminal)
        fmt::print(stderr, "\n");
      fmt::print(stderr, "grid {}: stopping {} running workers (they write their checkpoints)\n",
                 grid.name, running.size());
    }
    while (!stopping && static_cast<int>(running.size()) < jobs && !queue.empty()) {
      const std::size_t i = queue.front();
      queue.pop_front();
      running[spawn_task(grid, grid.runs[i], threads)] = {i, std::chrono::steady_clock::now()};
    }
    if (running.empty())
      break;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid > 0 && running.count(pid)) {
      const auto [i, started] = running[pid];
      running.erase(pid);
      const GridRun& run = grid.runs[i];
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      RunStatus s = run_status(run);
      if (s.state == RunState::done) {
        ++done;
        ++finished;
        finished_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      } else if (stopping && (code == 128 + SIGTERM || code == 128 + SIGINT)) {
        // Interrupted by us: resumed next time.
      } else {
        // A worker that died without recording its outcome (a crash) is recorded here.
        if (s.state == RunState::running || s.state == RunState::pending ||
            s.state == RunState::interrupted) {
          s.attempts += 1;
          record_attempt(run, RunState::failed, s.attempts, code,
                         tail_of_file(run.folder / "train.log", 20));
        }
        if (!stopping && s.attempts <= grid.max_retries) {
          queue.push_back(i);
        } else {
          ++failed;
          failed_runs.push_back(i);
        }
        if (terminal)
          fmt::print(stderr, "\r\033[K");
        fmt::print(stderr, "grid {}: run {} failed (exit {}, attempt {}): {}\n", grid.name, i, code,
                   s.attempts, run.folder.string());
      }
      status_line(true);
      continue;
    }
    status_line(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (terminal)
    fmt::print(stderr, "\n");
  fmt::print("grid {}: {}/{} done, {} failed{}\n", grid.name, done, total, failed,
             stopping ? ", stopped (re-run to resume)" : "");
  for (std::size_t i : failed_runs)
    fmt::print("failed: {} (see {}/train.log)\n", grid.runs[i].folder.string(),
               grid.runs[i].folder.string());
  if (stopping)
    return 128 + launcher_signal.load();
  return failed > 0 ? 1 : 0;
}

struct GridArgs {
  std::string file;
  std::vector<std::string> launcher_overrides;  // launcher.KEY=VALUE after the grid file
  bool dry_run = false;
  bool table_only = false;  // --table-only: write grid.json, run nothing
  int jobs = 0;
  std::string dir;
  std::size_t index = 0;
  long stop_with_parent = 0;  // run-task: the launcher's pid (its death stops this run)
  std::string scheduler;      // run-task: "slurm" in an array task
  int threads = 0;            // run-task: train.threads for the run (0: the run's own)
};

int run_grid(const GridArgs& a) {
  if (a.file.empty())
    throw Error("bcpo grid: give a grid file (bcpo grid GRID.yaml), or a subcommand: status");
  Grid grid = load_grid(a.file, a.launcher_overrides);
  const auto start = std::chrono::steady_clock::now();
  validate(grid);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (a.dry_run) {
    fmt::print("grid {}: {} runs ({} cells x {} seeds) in {}\n", grid.name, grid.runs.size(),
               grid.cell_first_run.size(),
               grid.cell_first_run.empty() ? 0 : grid.runs.size() / grid.cell_first_run.size(),
               grid.out.string());
    std::string out;
    for (const GridRun& r : grid.runs) {
      out += fmt::format("  [{}] {}/seed{}  {}", r.index, r.cell, r.seed,
                         r.config.filename().string());
      for (const auto& [group, row] : r.zip_rows)
        out += fmt::format(" ({}: {})", group, row);
      for (const auto& o : r.overrides)
        out += " " + o;
      out += "\n";
    }
    std::fwrite(out.data(), 1, out.size(), stdout);
    fmt::print("every run's config is valid (checked in {:.2f} s)\n", seconds);
    if (grid.launcher.name == "slurm")
      return submit_slurm(grid, true);
    return 0;
  }
  check_unchanged(grid);
  write_grid_json(grid);
  if (a.table_only) {
    const GridProgress p = grid_progress(grid);
    fmt::print("grid {}: wrote {} ({} runs, {} done); ran nothing\n", grid.name,
               (grid.out / "grid.json").string(), grid.runs.size(), p.done);
    return 0;
  }
  if (grid.launcher.name == "slurm") {
    if (a.jobs > 0)
      throw Error(
          "--jobs is for the local launcher; the slurm launcher takes launcher.max_parallel");
    return submit_slurm(grid, false);
  }
  int jobs = a.jobs > 0 ? a.jobs : grid.launcher.jobs;
  if (jobs <= 0)
    jobs = std::max(1u, std::thread::hardware_concurrency());
  return launch_local(grid, jobs);
}

int run_task(const GridArgs& a) {
  if (a.stop_with_parent > 0) {
    // A launcher that dies (even by SIGKILL) stops its workers like a Ctrl-C: checkpoint, exit.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != static_cast<pid_t>(a.stop_with_parent))
      return 128 + SIGTERM;  // it died before the line above
  }
  const Grid grid = read_grid_json(a.dir);
  if (a.index >= grid.runs.size()) {
    throw Error(fmt::format("{}: the grid has {} runs; --index {} is out of range", a.dir,
                            grid.runs.size(), a.index));
  }
  const GridRun& run = grid.runs[a.index];
  RunStatus before = run_status(run);
  if (before.state == RunState::done) {
    fmt::print("run {} is done: {}\n", run.index, run.folder.string());
    return 0;
  }
  if (before.damaged_summary)
    throw Error(fmt::format("run {}: {}", run.index, before.last_lines));
  fs::create_directories(run.folder);
  // One process per run folder: a second task for it (a relaunch while the old worker still
  // writes its checkpoint) waits for the first to end, then sees its outcome.
  const int lock = ::open((run.folder / ".grid_lock").c_str(), O_RDWR | O_CREAT, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX) != 0)
    throw Error((run.folder / ".grid_lock").string() + ": cannot lock the run folder");
  before = run_status(run);
  if (before.state == RunState::done) {
    fmt::print("run {} is done: {}\n", run.index, run.folder.string());
    return 0;
  }
  // The task's output goes to the run's log (appended over attempts).
  const fs::path log = run.folder / "train.log";
  std::fflush(stdout);
  std::fflush(stderr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0)
    throw Error(log.string() + ": cannot open");
  ::dup2(fd, STDOUT_FILENO);
  ::dup2(fd, STDERR_FILENO);
  ::close(fd);
  const bool resume = fs::exists(run.folder / "checkpoint.bcpo");
  const bool slurm = a.scheduler == "slurm";
  const std::string task = slurm ? current_array_task() : "";
  std::string where;
  if (!task.empty()) {
    const char* restarts = std::getenv("SLURM_RESTART_COUNT");
    where = fmt::format(", slurm task {} (restart {})", task, restarts ? restarts : "0");
  }
  fmt::print("=== grid {} run {} ({}){}, {} ===\n", grid.name, run.index, run.cell, where,
             resume ? "resuming from its checkpoint" : "starting");
  std::fflush(stdout);
  record_attempt(run, RunState::running, before.attempts, 0, "", task);
  TrainArgs t;
  if (resume) {
    t.resume = run.folder.string();
  } else {
    t.file = run.config.string();
    t.overrides = run.train_overrides();
    t.out = run.folder.string();
    t.overwrite = true;
  }
  // The launcher's share of the cores (an array task's: its --cpus-per-task), unless the grid
  // sets train.threads for the run itself.
  int threads = a.threads;
  if (threads == 0 && slurm) {
    const char* cpus = std::getenv("SLURM_CPUS_PER_TASK");
    threads = cpus ? std::atoi(cpus) : 1;
  }
  const bool grid_sets_threads =
      std::any_of(run.overrides.begin(), run.overrides.end(),
                  [](const std::string& o) { return o.rfind("train.threads=", 0) == 0; });
  if (threads > 0 && !grid_sets_threads) {
    t.overrides.push_back("train.threads=" +
                          std::to_string(std::clamp(threads, 1, kMaxRunThreads)));
  }
  int code = 1;
  try {
    code = train(t);
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    code = 1;
  }
  std::fflush(stdout);
  std::fflush(stderr);
  if (code == 0) {
    record_attempt(run, RunState::done, before.attempts, 0, "", task);
  } else if (code == 128 + SIGTERM || code == 128 + SIGINT) {
    record_attempt(run, RunState::interrupted, before.attempts, code, "", task);
    if (slurm)
      requeue_current_task("stopped by a signal, checkpoint written");
  } else {
    record_attempt(run, RunState::failed, before.attempts + 1, code, tail_of_file(log, 20), task);
    if (slurm && before.attempts + 1 <= grid.max_retries) {
      requeue_current_task(fmt::format("failed (exit {}), retry {} of {}", code,
                                       before.attempts + 1, grid.max_retries));
    }
  }
  std::fflush(stdout);
  return code;
}

int grid_status(const GridArgs& a) {
  const Grid grid = read_grid_json(a.dir);
  SchedulerView view;
  const bool slurm = grid.launcher.name == "slurm";
  if (slurm)
    view = query_scheduler(grid.out);
  // done, running, queued (slurm), interrupted, failed, pending: the folder's word, corrected by
  // what the scheduler still has of the run.
  std::map<std::string, int> counts;
  std::string details;
  for (const GridRun& r : grid.runs) {
    const RunStatus s = run_status(r);
    std::string state = to_string(s.state);
    std::string note;
    const auto task = view.tasks.find(r.index);
    if (s.state != RunState::done && task != view.tasks.end()) {
      state = task->second.state == "PENDING" || task->second.state == "REQUEUED" ? "queued"
                                                                                  : "running";
      if (s.state == RunState::failed || s.state == RunState::interrupted)
        note = fmt::format(" (after an attempt that {})", to_string(s.state));
    } else if (s.damaged_summary) {
      note = fmt::format(": {}", s.last_lines);
    } else if (slurm && view.reachable && s.state == RunState::running) {
      state = "interrupted";  // its task left the queue without recording an outcome
      note = " (its Slurm task ended without a checkpoint)";
    }
    ++counts[state];
    if (state == "failed" || state == "interrupted" || !note.empty()) {
      details += fmt::format("  {} {} (exit {}, failures {}){}\n", state, r.folder.string(),
                             s.exit_code, s.attempts, note);
    }
  }
  std::string line = fmt::format("grid {}: {} runs: {} done, {} running", grid.name,
                                 grid.runs.size(), counts["done"], counts["running"]);
  if (slurm)
    line += fmt::format(", {} queued", counts["queued"]);
  line += fmt::format(", {} interrupted, {} failed, {} pending", counts["interrupted"],
                      counts["failed"], counts["pending"]);
  fmt::print("{}\n", line);
  if (slurm && !view.reachable) {
    fmt::print("  (the scheduler was not reachable: {}; states from the run folders only)\n",
               view.problem);
  }
  std::fwrite(details.data(), 1, details.size(), stdout);
  return 0;
}

int grid_cancel(const GridArgs& a) {
  const Grid grid = read_grid_json(a.dir);
  if (grid.launcher.name != "slurm") {
    throw Error(a.dir + ": a " + grid.launcher.name +
                " grid; cancel is for slurm grids (stop a local grid with Ctrl-C)");
  }
  return cancel_slurm(grid.out);
}

const RegisterCommand command{
    "grid",
    "Run an ablation grid (configs x axes x seeds): validate, write grid.json, launch what is "
    "not done (local workers, or Slurm job arrays); `grid status DIR` shows each run's state, "
    "`grid cancel DIR` stops a slurm grid",
    [](CLI::App& app) -> Action {
      auto a = std::make_shared<GridArgs>();
      app.add_option("grid_file", a->file, "Grid file (configs/grids/*.yaml)");
      app.add_option("launcher_overrides", a->launcher_overrides,
                     "launcher.KEY=VALUE: the grid file's launcher changed for this call (e.g. "
                     "launcher.name=slurm launcher.partition=cpu launcher.time=02:00:00)");
      app.add_flag("--dry-run", a->dry_run,
                   "Validate every run and list them (folder, overrides); run nothing");
      app.add_flag("--table-only", a->table_only,
                   "Validate every run and write grid.json (a table of an older bcpo rewritten, "
                   "a folder prepared); run nothing")
          ->excludes("--dry-run");
      app.add_option("--jobs", a->jobs, "Parallel runs (default: launcher.jobs, else the cores)")
          ->check(positive());
      CLI::App* status = app.add_subcommand("status", "Each run's state in a grid folder");
      status->add_option("dir", a->dir, "The grid's output folder")->required();
      CLI::App* cancel =
          app.add_subcommand("cancel", "Cancel a slurm grid's queued and running tasks");
      cancel->add_option("dir", a->dir, "The grid's output folder")->required();
      CLI::App* task = app.add_subcommand("run-task", "Run one run of a grid folder (for workers)");
      task->add_option("dir", a->dir, "The grid's output folder")->required();
      task->add_option("--index", a->index, "The run's index in grid.json")->required();
      task->add_option("--stop-with-parent", a->stop_with_parent,
                       "Stop (with a checkpoint) when the process with this pid ends");
      task->add_option("--threads", a->threads,
                       "train.threads for the run (0: the run's own; the launcher gives each "
                       "run its share of the cores)")
          ->check(CLI::Range(0, 1 << 20));
      task->add_option("--scheduler", a->scheduler,
                       "slurm: an array task (requeues itself when stopped or retried)")
          ->check(CLI::IsMember({"slurm"}));
      return [a, status, cancel, task]() -> int {
        if (status->parsed())
          return grid_status(*a);
        if (cancel->parsed())
          return grid_cancel(*a);
        if (task->parsed())
          return run_task(*a);
        return run_grid(*a);
      };
    }};

}  // namespace
}  // namespace bcpo::cli
