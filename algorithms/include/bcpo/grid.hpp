#pragma once
// Ablation grids: a grid file names base configs, axes of dotted overrides (their cartesian
// product), zip groups (lists that vary together), seeds and overrides for every run; it expands
// to one run per (config, cell, seed), each with a stable folder under the grid's output folder.
//
//   name: cartpole_methods
//   out: runs/grids/cartpole_methods        # default runs/grids/<name> (relative to the cwd)
//   configs: [../cartpole_bcpo.yaml, ../cartpole_dr.yaml]   # relative to the grid file
//   axes:                                   # cartesian product, in this order
//     agent.lr: [1e-3, 3e-4]
//   zip:                                    # named groups whose lists vary together
//     budget: {train.total_steps: [10000, 20000], train.eval_every: [2500, 5000]}
//     # optional `labels: [short, long]` names each row for `bcpo report --by budget`
//   seeds: [0, 1, 2]
//   overrides: {train.eval_grid_episodes: 3}   # every run
//   max_retries: 1
//   launcher: {name: local, jobs: 2}      # or {name: slurm, time: "04:00:00", ...}
//
// Folders: <out>/<config name>[__<axis>=<value>...]/seed<seed>, the axis named by the last part
// of its key (the whole key where two axes would share it). <out>/grid.json is the expanded
// table. A run folder is done when it holds summary.json and model/config.yaml, interrupted
// when it holds a checkpoint without them, failed when its grid_run.json says so.
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "bcpo/config.hpp"

namespace bcpo {

// The slurm launcher's section: per-task resources and the array's limits (docs/grids.md).
struct SlurmOptions {
  int max_parallel = 0;  // tasks of an array running at once (%N); 0: no limit
  std::string partition, time, mem, account, qos;  // "" leaves Slurm's default
  int cpus_per_task = 1;
  int signal_grace = 120;           // --signal=B:TERM@<seconds> before the time limit
  int max_array_size = 0;           // 0: the cluster's MaxArraySize
  std::vector<std::string> sbatch;  // extra #SBATCH options, e.g. --constraint=avx512
  std::string program;              // the bcpo the tasks run; "" : this one
};

struct GridLauncher {
  std::string name = "local";  // local | slurm
  int jobs = 0;                // local: parallel runs (0: the number of cores)
  SlurmOptions slurm;
};

struct GridRun {
  std::size_t index = 0;
  std::filesystem::path config;        // absolute
  std::vector<std::string> overrides;  // "key=value", the cell's then the grid's, without seed
  std::int64_t seed = 0;
  std::string cell;              // the folder name of the cell (all seeds share it)
  std::filesystem::path folder;  // absolute: <out>/<cell>/seed<seed>
  std::string config_hash;       // of the resolved config, once validated (grid.json)
  // Per zip group, in order: the group's name and this run's row (its label, or its values).
  std::vector<std::pair<std::string, std::string>> zip_rows;
  // The overrides as train takes them: these plus seed=<seed>.
  std::vector<std::string> train_overrides() const;
};

struct Grid {
  std::filesystem::path file;  // the grid file
  std::string name;
  std::filesystem::path out;  // absolute
  int max_retries = 0;
  GridLauncher launcher;
  std::vector<std::string> axis_keys;  // the varied keys (axes, then zip members), for reports
  std::vector<std::string> zip_names;  // the zip groups, for `bcpo report --by <group>`
  std::vector<GridRun> runs;
  // The distinct cells (runs without the seed), in order, with the index of their first run.
  std::vector<std::size_t> cell_first_run;
};

// Reads and expands a grid file (strict: unknown keys, empty axes, zip lists of unequal length,
// a duplicate folder are ConfigErrors with file:line).
// `launcher_overrides`: `launcher.KEY=VALUE` assignments from the command line, applied to the
// file's launcher section (a different `launcher.name` starts from that launcher's defaults,
// since the two launchers take different keys); any other key is refused: the runs are what the
// file says.
Grid load_grid(const std::filesystem::path& file,
               const std::vector<std::string>& launcher_overrides = {});

// grid.json: the expanded table. write_grid_json replaces it atomically.
void write_grid_json(const Grid& grid);
// A fingerprint of a run's resolved config: its text without the seed, and the seed (FNV-1a,
// hex).
std::string config_fingerprint(const std::string& config_without_seed, std::int64_t seed);

// Reads <dir>/grid.json back into runs (for run-task and status); a missing or malformed file is
// an error naming it.
Grid read_grid_json(const std::filesystem::path& dir);

enum class RunState { pending, running, done, interrupted, failed };
const char* to_string(RunState state);

struct RunStatus {
  RunState state = RunState::pending;
  int attempts = 0;
  int exit_code = 0;
  std::string last_lines;  // the end of the run's log, for a failed one
  std::string job;         // the scheduler's task that ran the last attempt ("" when local)
  // Finished, but its summary.json was emptied or overwritten afterwards: failed for good, since
  // training it again would replace what is left of the run.
  bool damaged_summary = false;
};

// From the run folder (summary.json, checkpoint.bcpo, grid_run.json).
RunStatus run_status(const GridRun& run);
// What a launcher finds in the run folders: done runs, failed runs with no retries left, and
// the indices of the others (pending, interrupted, failed with retries left), in order.
struct GridProgress {
  int done = 0;
  int failed_for_good = 0;
  std::vector<std::size_t> to_run;
};
GridProgress grid_progress(const Grid& grid);
// Records an attempt's outcome in <folder>/grid_run.json (atomically).
void record_attempt(const GridRun& run, RunState state, int attempts, int exit_code,
                    const std::string& last_lines, const std::string& job = "");

// The last `lines` lines of a text file ("" when it does not exist).
std::string tail_of_file(const std::filesystem::path& file, int lines);

}  // namespace bcpo
