#include "grid_slurm.hpp"

#include <cstdlib>
#include <vector>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/process.hpp"

namespace bcpo::cli {

namespace fs = std::filesystem;

namespace {

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' '))
    s.pop_back();
  return s;
}

std::string failure_text(const ProcessResult& r) {
  const std::string said = trimmed(r.errors.empty() ? r.output : r.errors);
  return said.empty() ? fmt::format("exit {}", r.exit_code)
                      : fmt::format("exit {}: {}", r.exit_code, said);
}

std::size_t cluster_max_array_size(std::string* problem) {
  const ProcessResult r = run_process({"scontrol", "show", "config"});
  if (r.exit_code != 0) {
    *problem = "scontrol show config: " + failure_text(r);
    return 0;
  }
  return slurm::parse_max_array_size(r.output);
}

}  // namespace

std::string current_array_task() {
  const char* job = std::getenv("SLURM_ARRAY_JOB_ID");
  const char* task = std::getenv("SLURM_ARRAY_TASK_ID");
  if (job == nullptr || task == nullptr || *job == '\0' || *task == '\0')
    return "";
  return std::string(job) + "_" + task;
}

SchedulerView query_scheduler(const fs::path& grid_out) {
  SchedulerView view;
  const std::vector<slurm::Submission> submissions = slurm::read_submissions(grid_out);
  const ProcessResult r = run_process({"squeue", "-h", "-r", "--me", "-o", slurm::kSqueueFormat});
  if (r.exit_code != 0) {
    view.problem = "squeue: " + failure_text(r);
    return view;
  }
  view.reachable = true;
  view.tasks = slurm::grid_tasks(submissions, slurm::parse_squeue(r.output));
  return view;
}

int submit_slurm(const Grid& grid, bool dry_run) {
  const SlurmOptions& o = grid.launcher.slurm;
  SchedulerView view;
  if (!dry_run) {
    view = query_scheduler(grid.out);
    if (!view.reachable) {
      throw Error(fmt::format(
          "{}: the slurm launcher cannot reach the scheduler ({}). Run bcpo grid where sbatch and "
          "squeue work (a login node; SLURM_CONF if the cluster needs it), or use launcher: "
          "{{name: local}}",
          grid.file.string(), view.problem));
    }
  }
  const GridProgress progress = grid_progress(grid);
  const int done = progress.done, failed = progress.failed_for_good;
  std::vector<std::size_t> to_submit;
  int queued = 0;
  for (const std::size_t index : progress.to_run) {
    if (view.tasks.count(index) != 0)
      ++queued;  // already in the scheduler's queue
    else
      to_submit.push_back(index);
  }

  std::string problem;
  std::size_t max_array = o.max_array_size > 0 ? static_cast<std::size_t>(o.max_array_size)
                                               : cluster_max_array_size(&problem);
  std::string max_note;
  if (max_array == 0) {
    if (!dry_run)
      throw Error("grid: cannot read the cluster's MaxArraySize (" + problem +
                  "); set launcher.max_array_size");
    max_array = 1001;  // Slurm's default
    max_note = " (Slurm's default MaxArraySize 1001: the cluster's is read at submission)";
  }
  const auto chunks = slurm::split_arrays(to_submit, max_array, o.max_parallel);
  const fs::path program = o.program.empty() ? this_program() : fs::path(o.program);
  const std::string script = slurm::batch_script(grid, program);
  const fs::path dir = slurm::slurm_dir(grid);
  const fs::path script_file = dir / "grid.sbatch";
  const fs::path logs = dir / "logs";

  fmt::print("grid {}: {} runs, {} done, {} queued or running, {} failed for good, {} to submit\n",
             grid.name, grid.runs.size(), done, queued, failed, to_submit.size());
  if (dry_run) {
    fmt::print("would write {}:\n{}", script_file.string(), script);
    for (const auto& c : chunks) {
      fmt::print("would submit: sbatch --array={} --output={}/%A_%a.out {} {}   ({} runs){}\n",
                 c.spec, logs.string(), script_file.string(), c.offset, c.runs, max_note);
    }
    return 0;
  }
  if (chunks.empty())
    return failed > 0 ? 1 : 0;

  fs::create_directories(logs);
  write_file_atomically(script_file, script);
  fs::permissions(script_file, fs::perms::owner_exec, fs::perm_options::add);
  std::vector<slurm::Submission> submissions = slurm::read_submissions(grid.out);
  std::string listed;
  for (const auto& c : chunks) {
    const ProcessResult r = run_process({"sbatch", "--parsable", "--array=" + c.spec,
                                         "--output=" + (logs / "%A_%a.out").string(),
                                         script_file.string(), std::to_string(c.offset)});
    const std::string id = trimmed(r.output.substr(0, r.output.find(';')));
    if (r.exit_code != 0 || id.empty()) {
      throw Error(fmt::format("grid {}: sbatch --array={} failed ({}){}", grid.name, c.spec,
                              failure_text(r),
                              listed.empty() ? "" : "; submitted before it:" + listed));
    }
    submissions.push_back({id, c.offset, c.spec});
    slurm::write_submissions(grid.out, submissions);  // each as it is accepted
    listed += fmt::format(" {} (runs {}+[{}])", id, c.offset, c.spec);
  }
  fmt::print("grid {}: submitted {} runs as {} array job(s):{}\n", grid.name, to_submit.size(),
             chunks.size(), listed);
  fmt::print("follow with: bcpo grid status {}\nstop with:   bcpo grid cancel {}\n",
             grid.out.string(), grid.out.string());
  return 0;
}

int cancel_slurm(const fs::path& grid_out) {
  const std::vector<slurm::Submission> submissions = slurm::read_submissions(grid_out);
  if (submissions.empty()) {
    fmt::print("{}: no Slurm jobs were submitted for this grid\n", grid_out.string());
    return 0;
  }
  const SchedulerView view = query_scheduler(grid_out);
  if (!view.reachable)
    throw Error("grid cancel: cannot reach the scheduler (" + view.problem + ")");
  std::vector<std::string> args = {"scancel"};
  std::map<std::string, bool> live;
  for (const auto& [index, task] : view.tasks)
    live[task.array_job] = true;
  for (const auto& s : submissions) {
    if (live.count(s.job_id))
      args.push_back(s.job_id);
  }
  if (args.size() == 1) {
    fmt::print("{}: none of its {} array job(s) is queued or running\n", grid_out.string(),
               submissions.size());
    return 0;
  }
  const ProcessResult r = run_process(args);
  if (r.exit_code != 0)
    throw Error("grid cancel: scancel failed (" + failure_text(r) + ")");
  fmt::print(
      "cancelled {} array job(s) ({} runs queued or running); running runs write their "
      "checkpoints and are not requeued. bcpo grid GRID.yaml submits what is left\n",
      args.size() - 1, view.tasks.size());
  return 0;
}

void requeue_current_task(const std::string& why) {
  const std::string task = current_array_task();
  if (task.empty())
    return;
  // A cancelled job is COMPLETING by now; one told to stop at its time limit, or by
  // `scancel --signal`, is still RUNNING.
  const ProcessResult state = run_process({"squeue", "-h", "-j", task, "-o", "%T"});
  const std::string now = trimmed(state.output);
  if (state.exit_code != 0 || now != "RUNNING") {
    fmt::print("slurm task {}: {}; not requeued (the job is {})\n", task, why,
               state.exit_code != 0 ? failure_text(state) : now);
    return;
  }
  const ProcessResult r = run_process({"scontrol", "requeue", task});
  if (r.exit_code != 0) {
    fmt::print("slurm task {}: {}; requeue failed ({})\n", task, why, failure_text(r));
    return;
  }
  fmt::print("slurm task {}: {}; requeued (it resumes from the checkpoint when it starts again)\n",
             task, why);
}

}  // namespace bcpo::cli
