#pragma once
// The slurm launcher's side of `bcpo grid`: submitting the arrays, reading their state back from
// squeue, cancelling them, and a task's requeue when it was stopped or failed (bcpo/slurm.hpp).
#include <filesystem>
#include <map>
#include <string>

#include "bcpo/grid.hpp"
#include "bcpo/slurm.hpp"

namespace bcpo::cli {

// Submits every run that is not done, failed for good, or already queued; dry_run prints what it
// would submit. Returns the exit code.
int submit_slurm(const Grid& grid, bool dry_run);

struct SchedulerView {
  bool reachable = false;
  std::string problem;                             // why not
  std::map<std::size_t, slurm::QueuedTask> tasks;  // run index -> its task still in the queue
};
// The grid's tasks still known to the scheduler (from <out>/slurm/jobs.json and squeue).
SchedulerView query_scheduler(const std::filesystem::path& grid_out);

// scancel of every array of the grid; the running tasks checkpoint and are not requeued.
int cancel_slurm(const std::filesystem::path& grid_out);

// "<array job>_<task>" of the task this process runs in ("" outside an array task).
std::string current_array_task();

// After a task's run stopped (interrupted) or failed with retries left: requeues the task when
// the scheduler still has it running (a cancelled job is left cancelled). Says why in the log.
void requeue_current_task(const std::string& why);

}  // namespace bcpo::cli
