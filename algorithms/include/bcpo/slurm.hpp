#pragma once
// The slurm launcher: a grid becomes job arrays of `bcpo grid run-task` calls, one task per run.
// One batch script per grid (<out>/slurm/grid.sbatch) takes the array's offset as its argument,
// so a grid larger than the cluster's MaxArraySize is several arrays of the same script; the
// submitted arrays are listed in <out>/slurm/jobs.json. Nothing here reaches the trainer: a task
// that is told to stop (SIGTERM at its time limit, or a preemption) checkpoints like any
// interrupted run and requeues itself (docs/grids.md).
#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bcpo/grid.hpp"

namespace bcpo::slurm {

// "0-3,5,7-9" for ids sorted ascending without repeats.
std::string array_ranges(const std::vector<std::size_t>& ids);

struct ArrayChunk {
  std::size_t offset = 0;  // run index = offset + SLURM_ARRAY_TASK_ID
  std::string spec;        // for --array, with %max_parallel when set
  std::size_t runs = 0;
};
// Splits run indices (sorted) into arrays whose task ids stay below max_array_size.
std::vector<ArrayChunk> split_arrays(const std::vector<std::size_t>& runs,
                                     std::size_t max_array_size, int max_parallel);

// The batch script: the #SBATCH lines of the launcher section, then the task's run.
std::string batch_script(const Grid& grid, const std::filesystem::path& program);

struct Submission {
  std::string job_id;  // the array's job id
  std::size_t offset = 0;
  std::string spec;
};
std::filesystem::path slurm_dir(const Grid& grid);
std::vector<Submission> read_submissions(const std::filesystem::path& grid_out);
void write_submissions(const std::filesystem::path& grid_out, const std::vector<Submission>& all);

struct QueuedTask {
  std::string array_job;  // %F
  std::size_t task = 0;   // %K
  std::string state;      // %T: PENDING, RUNNING, COMPLETING, ...
  std::string reason;     // %r
};
// What `squeue -h -r -o "%F|%K|%T|%r"` prints; lines that are not array tasks are skipped.
std::vector<QueuedTask> parse_squeue(const std::string& text);
inline constexpr const char* kSqueueFormat = "%F|%K|%T|%r";
// Run index -> the scheduler's state, for the tasks of this grid's submissions still queued.
std::map<std::size_t, QueuedTask> grid_tasks(const std::vector<Submission>& submissions,
                                             const std::vector<QueuedTask>& queue);

// MaxArraySize from `scontrol show config` (0 when it is not there).
std::size_t parse_max_array_size(const std::string& show_config);

}  // namespace bcpo::slurm
