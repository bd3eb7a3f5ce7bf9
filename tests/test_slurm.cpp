// The slurm launcher on a real single-node Slurm (scripts/slurm-local.sh: munge, slurmctld and
// slurmd on localhost, private ports and files): the tiny grid submitted as job arrays (split at a
// MaxArraySize of 5), one running task stopped with SIGTERM and requeued, every run ending as the
// local launcher's; and `bcpo grid cancel`. Needs root and the packages slurm-wlm and munge
// (scripts/install-deps.sh --slurm); without them it says SKIPPED and ctest counts it skipped.
// The cluster is stopped when the tests end, and by the ctest cleanup fixture if they crash.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "background_run.hpp"
#include "bcpo/grid.hpp"
#include "bcpo/slurm.hpp"
#include "run_command.hpp"
#include "tiny_grid.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kClusterDir = BCPO_SLURM_TEST_DIR;

bcpo::test::CommandResult shell(const std::string& command) {
  return bcpo::test::run_command(command);
}

bcpo::test::CommandResult bcpo_cli(const std::string& args) {
  return shell("'" BCPO_EXE "' " + args);
}

// Why this machine cannot run the cluster ("" when it can).
std::string missing_requirement() {
  if (::geteuid() != 0)
    return "needs root (slurmd)";
  if (shell("command -v slurmctld && command -v slurmd && command -v munged").exit_code != 0)
    return "slurm-wlm and munge are not installed (scripts/install-deps.sh --slurm)";
  return "";
}

// One cluster for the test binary, stopped at exit (also after a failed test).
class Cluster {
 public:
  static Cluster& get() {
    static Cluster cluster;
    return cluster;
  }
  bool up() const { return up_; }
  const std::string& problem() const { return problem_; }
  ~Cluster() {
    if (started_)
      shell("bash '" BCPO_SOURCE_DIR "/scripts/slurm-local.sh' stop '" + kClusterDir.string() +
            "'");
  }

 private:
  Cluster() {
    problem_ = missing_requirement();
    if (!problem_.empty())
      return;
    const std::string script = "bash '" BCPO_SOURCE_DIR "/scripts/slurm-local.sh' ";
    shell(script + "stop '" + kClusterDir.string() + "'");
    fs::remove_all(kClusterDir);
    started_ = true;
    const auto r =
        shell("SLURM_LOCAL_MAX_ARRAY_SIZE=5 " + script + "start '" + kClusterDir.string() + "'");
    if (r.exit_code != 0) {
      problem_ = "the cluster did not start: " + r.output;
      return;
    }
    ::setenv("SLURM_CONF", (kClusterDir / "slurm.conf").c_str(), 1);
    up_ = true;
  }
  bool started_ = false, up_ = false;
  std::string problem_;
};

// True once the cluster is up; otherwise reports the test skipped (ctest's SKIP_REGULAR_EXPRESSION)
// or fails when the machine could run it but the cluster did not start.
bool cluster_ready() {
  Cluster& c = Cluster::get();
  if (c.up())
    return true;
  if (missing_requirement().empty())
    FAIL(c.problem());
  std::cout << "SKIPPED: " << c.problem() << std::endl;
  return false;
}

fs::path write(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

// The scheduler's state of one array task ("" once it left the queue).
std::string task_state(const std::string& task) {
  std::string out = shell("squeue -h -j " + task + " -o %T 2>/dev/null").output;
  while (!out.empty() && (out.back() == '\n' || out.back() == ' '))
    out.pop_back();
  return out;
}

// Polls `done` every `every_ms` (each poll starts squeue or bcpo: not too often, the runs
// need the cores).
template <class Predicate>
bool wait_until(Predicate done, double seconds, int every_ms = 250) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done())
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(every_ms));
  }
  return done();
}

std::string status_of(const fs::path& out) {
  return bcpo_cli("grid status '" + out.string() + "'").output;
}

}  // namespace

TEST_CASE(
    "slurm launcher: arrays on a real Slurm, a stopped task requeued, the same runs as local") {
  if (!cluster_ready())
    return;
  const fs::path dir = bcpo::test::fresh_temp_dir("slurm", "grid");
  fs::create_directories(dir);
  constexpr int kSteps = 8000;  // a few seconds a run: long enough to stop one on its way

  const fs::path local_out = dir / "local";
  const auto local =
      bcpo_cli("grid '" +
               write(dir / "local.yaml", bcpo::test::tiny_grid(local_out, kSteps)).string() + "'");
  INFO(local.output);
  REQUIRE(local.exit_code == 0);

  const fs::path out = dir / "slurm";
  const fs::path file =
      write(dir / "slurm.yaml",
            bcpo::test::tiny_grid(out, kSteps, "{name: slurm, max_parallel: 2, time: '10:00'}"));
  const auto submitted = bcpo_cli("grid '" + file.string() + "'");
  INFO(submitted.output);
  REQUIRE(submitted.exit_code == 0);
  // MaxArraySize 5: runs 0-4 and 5-7 are two arrays.
  CHECK_THAT(submitted.output, Contains("submitted 8 runs as 2 array job(s)"));
  const auto jobs = bcpo::slurm::read_submissions(out);
  REQUIRE(jobs.size() == 2);
  CHECK(jobs[0].offset == 0);
  CHECK(jobs[1].offset == 5);
  CHECK(jobs[1].spec == "0-2%2");

  // Run 0, once under way (its first checkpoint written), is told to stop as at a time limit.
  const bcpo::Grid grid = bcpo::read_grid_json(out);
  const bcpo::GridRun& run = grid.runs[0];
  const std::string task = jobs[0].job_id + "_0";
  REQUIRE(wait_until(
      [&] { return fs::exists(run.folder / "checkpoint.bcpo") && task_state(task) == "RUNNING"; },
      120, 20));
  // The signal goes with scancel's first request; once the task is requeued, scancel retries it
  // for a minute and a half ("Job can not be altered now"), which would reach the restarted task.
  shell("timeout 3 scancel --signal=TERM --full " + task);
  // It writes its checkpoint and requeues itself; Slurm holds a requeued job back for about
  // 120 s, which the status shows as queued, then lets it start now.
  REQUIRE(wait_until(
      [&] {
        return bcpo::run_status(run).state == bcpo::RunState::interrupted &&
               task_state(task) == "PENDING";
      },
      60));
  const std::string while_held = status_of(out);
  INFO(while_held);
  CHECK_THAT(while_held, Contains("queued") && Contains("after an attempt that interrupted"));
  // Slurm may set the hold again as the requeue completes: asked until the task starts.
  REQUIRE(wait_until(
      [&] {
        if (task_state(task) != "PENDING")
          return true;
        shell("scontrol update JobId=" + task + " StartTime=now");
        return false;
      },
      60, 1000));

  REQUIRE(
      wait_until([&] { return status_of(out).find("8 runs: 8 done") != std::string::npos; }, 300));
  const std::string log = bcpo::test::read_file(run.folder / "train.log");
  INFO(log);
  CHECK_THAT(log, Contains("slurm task " + task + " (restart 1), resuming from its checkpoint"));
  CHECK_THAT(log, Contains("requeued"));
  CHECK(bcpo::run_status(run).job == task);

  // Every run, the stopped one included, ends as the local launcher's.
  const bcpo::Grid local_grid = bcpo::read_grid_json(local_out);
  for (std::size_t i = 0; i < grid.runs.size(); ++i) {
    INFO(grid.runs[i].folder.string());
    CHECK(bcpo::test::read_file(grid.runs[i].folder / "model" / "agent.state") ==
          bcpo::test::read_file(local_grid.runs[i].folder / "model" / "agent.state"));
    CHECK(bcpo::test::metrics_without_timing(grid.runs[i].folder / "metrics.csv") ==
          bcpo::test::metrics_without_timing(local_grid.runs[i].folder / "metrics.csv"));
  }
  const auto report = bcpo_cli("report '" + out.string() + "' --metric final_eval_return");
  INFO(report.output);
  CHECK(report.exit_code == 0);
  CHECK_THAT(report.output, Contains("8 runs in 4 groups"));

  // Submitting again submits nothing.
  const auto again = bcpo_cli("grid '" + file.string() + "'");
  CHECK(again.exit_code == 0);
  CHECK_THAT(again.output, Contains("8 done") && Contains("0 to submit"));
}

TEST_CASE(
    "slurm launcher: grid cancel stops the tasks with checkpoints, a new submission resumes") {
  if (!cluster_ready())
    return;
  const fs::path dir = bcpo::test::fresh_temp_dir("slurm", "cancel");
  fs::create_directories(dir);
  const fs::path out = dir / "out";
  // Runs long enough to be cancelled on their way.
  std::string text = bcpo::test::tiny_grid(out, 20000, "{name: slurm, max_parallel: 2}");
  text.replace(text.find("seeds: [0, 1]"), 13, "seeds: [0]");
  const fs::path file = write(dir / "g.yaml", text);
  REQUIRE(bcpo_cli("grid '" + file.string() + "'").exit_code == 0);
  const bcpo::Grid grid = bcpo::read_grid_json(out);
  REQUIRE(grid.runs.size() == 4);
  REQUIRE(wait_until(
      [&] {
        return fs::exists(grid.runs[0].folder / "checkpoint.bcpo") &&
               fs::exists(grid.runs[1].folder / "checkpoint.bcpo");
      },
      120));
  const auto cancelled = bcpo_cli("grid cancel '" + out.string() + "'");
  INFO(cancelled.output);
  REQUIRE(cancelled.exit_code == 0);
  CHECK_THAT(cancelled.output, Contains("cancelled 1 array job(s)"));
  // Nothing is requeued: the queue empties and the two started runs are interrupted.
  REQUIRE(wait_until(
      [&] {
        return bcpo::slurm::parse_squeue(
                   shell("squeue -h -r -o '" + std::string(bcpo::slurm::kSqueueFormat) + "'")
                       .output)
            .empty();
      },
      60));
  for (std::size_t i : {std::size_t{0}, std::size_t{1}}) {
    INFO(bcpo::test::read_file(grid.runs[i].folder / "train.log"));
    CHECK(bcpo::run_status(grid.runs[i]).state == bcpo::RunState::interrupted);
  }
  const std::string status = status_of(out);
  INFO(status);
  CHECK_THAT(status, Contains("2 interrupted") && Contains("0 queued"));
  CHECK_THAT(bcpo_cli("grid cancel '" + out.string() + "'").output,
             Contains("none of its 1 array job(s) is queued or running"));

  // A new submission takes the four runs again (two resume), and they finish.
  const auto resubmitted = bcpo_cli("grid '" + file.string() + "'");
  INFO(resubmitted.output);
  CHECK_THAT(resubmitted.output, Contains("submitted 4 runs"));
  REQUIRE(
      wait_until([&] { return status_of(out).find("4 runs: 4 done") != std::string::npos; }, 300));
  CHECK_THAT(bcpo::test::read_file(grid.runs[0].folder / "train.log"),
             Contains("resuming from its checkpoint"));
}
