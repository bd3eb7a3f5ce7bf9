// Ablation grids: expansion (axes, zip groups, seeds, folder names), validation of every cell
// before any run starts, and the local launcher (finished runs skipped, a killed grid resumed,
// every run identical to the same run made alone).
#include <catch2/catch.hpp>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "background_run.hpp"
#include "bcpo/error.hpp"
#include "bcpo/grid.hpp"
#include "message_of.hpp"
#include "run_command.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path dir = bcpo::test::fresh_temp_dir("grid", name);
  fs::create_directories(dir);
  return dir;
}

fs::path write(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

bcpo::test::CommandResult bcpo_cli(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

// Tiny SAC runs on the native CartPole and Pendulum: 2 configs x 2 learning rates x 2 seeds.
std::string tiny_grid(const fs::path& out, int steps) {
  return "name: tiny\n"
         "out: " +
         out.string() +
         "\n"
         "configs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml, " BCPO_SOURCE_DIR
         "/configs/pendulum_sac.yaml]\n"
         "axes:\n  agent.lr: [1e-3, 3e-4]\n"
         "seeds: [0, 1]\n"
         "overrides:\n"
         "  train.total_steps: " +
         std::to_string(steps) +
         "\n"
         "  train.warmup_steps: 200\n  train.eval_every: 500\n  train.eval_episodes: 1\n"
         "  train.eval_grid_episodes: 1\n  train.checkpoint_every: 200\n"
         "  agent.actor_hidden: [32, 32]\n  agent.critic_hidden: [32, 32]\n"
         "launcher: {name: local, jobs: 2}\n";
}

}  // namespace

TEST_CASE("grid: axes multiply, zip groups vary together, seeds repeat every cell") {
  const fs::path dir = temp_dir("expand");
  const fs::path file = write(dir / "g.yaml",
                              "name: g\nout: out\n"
                              "configs: [" BCPO_SOURCE_DIR
                              "/configs/cartpole_sac.yaml]\n"
                              "axes:\n  agent.lr: [1e-3, 3e-4]\n"
                              "  agent.actor_hidden: [[64, 64], [16]]\n"
                              "zip:\n  budget: {train.total_steps: [1000, 2000],"
                              " train.eval_every: [500, 1000]}\n"
                              "seeds: [3, 4]\n"
                              "overrides: {train.eval_episodes: 1}\n");
  const bcpo::Grid grid = bcpo::load_grid(file);
  REQUIRE(grid.runs.size() == 2 * 2 * 2 * 2);
  CHECK(grid.cell_first_run.size() == 8);
  CHECK(grid.axis_keys == std::vector<std::string>{"agent.lr", "agent.actor_hidden",
                                                   "train.total_steps", "train.eval_every"});
  const bcpo::GridRun& first = grid.runs.front();
  CHECK(first.cell ==
        "cartpole_sac__lr=1e-3__actor_hidden=64x64__total_steps=1000__eval_every=500");
  CHECK(first.seed == 3);
  CHECK(first.folder == fs::absolute("out") / first.cell / "seed3");
  CHECK(first.overrides == std::vector<std::string>{"agent.lr=1e-3", "agent.actor_hidden=[64, 64]",
                                                    "train.total_steps=1000",
                                                    "train.eval_every=500",
                                                    "train.eval_episodes=1"});
  CHECK(grid.runs[1].seed == 4);
  CHECK(grid.runs[1].cell == first.cell);
  // The zip members move together: no cell pairs 1000 steps with eval_every 1000.
  std::set<std::string> cells;
  for (const auto& r : grid.runs) {
    cells.insert(r.cell);
    const bool short_budget = r.cell.find("total_steps=1000") != std::string::npos;
    CHECK((r.cell.find("eval_every=500") != std::string::npos) == short_budget);
  }
  CHECK(cells.size() == 8);
  // Stable: the same file gives the same folders.
  const bcpo::Grid again = bcpo::load_grid(file);
  for (std::size_t i = 0; i < grid.runs.size(); ++i)
    CHECK(again.runs[i].folder == grid.runs[i].folder);
}

TEST_CASE("grid: a malformed grid file is refused with its file and line") {
  const fs::path dir = temp_dir("bad");
  const std::string head = "name: g\nconfigs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml]\n";
  const auto message = [&](const std::string& body) {
    const fs::path file = write(dir / "g.yaml", head + body);
    return bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(file); });
  };
  CHECK_THAT(message("axis:\n  agent.lr: [1]\n"),
             Contains("g.yaml:3") && Contains("unknown key 'axis'") && Contains("'axes'"));
  CHECK_THAT(message("axes:\n  agent.lr: 1e-3\n"),
             Contains("g.yaml:4") && Contains("expected a non-empty list"));
  CHECK_THAT(message("zip:\n  b: {train.total_steps: [1, 2], train.eval_every: [1]}\n"),
             Contains("1 values, but 'train.total_steps' has 2"));
  CHECK_THAT(message("axes: {agent.lr: [1]}\noverrides: {agent.lr: 2}\n"),
             Contains("g.yaml:4") && Contains("'agent.lr' is varied (or set) twice"));
  CHECK_THAT(message("axes: {seed: [1, 2]}\n"), Contains("seeds are given by 'seeds:'"));
  CHECK_THAT(message("seeds: [1, 1]\n"), Contains("would share the folder"));
  CHECK_THAT(message("launcher: {name: pbs}\n"), Contains("unknown launcher 'pbs'"));
  const fs::path missing = write(dir / "m.yaml", "name: g\nconfigs: [nope.yaml]\n");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(missing); }),
             Contains("m.yaml:2") && Contains("config file not found"));
}

TEST_CASE("grid --dry-run lists every run and refuses a bad cell before anything starts") {
  const fs::path dir = temp_dir("dry");
  const fs::path out = dir / "out";
  const auto listing =
      bcpo_cli("grid '" + write(dir / "g.yaml", tiny_grid(out, 600)).string() + "' --dry-run");
  INFO(listing.output);
  REQUIRE(listing.exit_code == 0);
  CHECK_THAT(listing.output, Contains("grid tiny: 8 runs (4 cells x 2 seeds)") &&
                                 Contains("[7] pendulum_sac__lr=3e-4/seed1  pendulum_sac.yaml "
                                          "agent.lr=3e-4 train.total_steps=600") &&
                                 Contains("every run's config is valid"));
  CHECK_FALSE(fs::exists(out));

  // One bad value in one cell: the whole grid is refused, naming the cell; nothing runs.
  std::string bad = tiny_grid(out, 600);
  bad.replace(bad.find("[1e-3, 3e-4]"), 12, "[1e-3, -1]");
  const auto refused = bcpo_cli("grid '" + write(dir / "bad.yaml", bad).string() + "'");
  INFO(refused.output);
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.output, Contains("agent.lr") && Contains("grid cell cartpole_sac__lr=-1"));
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("grid: the local launcher runs every run, and a killed grid resumes exactly") {
  const fs::path dir = temp_dir("launch");
  const fs::path out = dir / "out";
  const fs::path file = write(dir / "g.yaml", tiny_grid(out, 3000));

  // Killed with SIGKILL once some runs have finished and others are under way.
  const pid_t pid =
      bcpo::test::start_background("'" BCPO_EXE "' grid '" + file.string() + "'", dir / "log1");
  const fs::path first_done = out / "cartpole_sac__lr=1e-3" / "seed0" / "summary.json";
  REQUIRE(bcpo::test::wait_for_file(first_done, pid));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGKILL);
  bcpo::test::wait_exit(pid);
  const auto status = bcpo_cli("grid status '" + out.string() + "'");
  INFO(status.output);
  CHECK_THAT(status.output, Contains("grid tiny: 8 runs: "));
  CHECK_THAT(status.output, !Contains(": 8 done"));

  // The finished ones are left alone (their files untouched), the others finish.
  std::map<fs::path, fs::file_time_type> finished;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (e.path().filename() == "summary.json")
      finished[e.path()] = fs::last_write_time(e.path());
  }
  REQUIRE_FALSE(finished.empty());
  const auto rerun = bcpo_cli("grid '" + file.string() + "'");
  INFO(bcpo::test::read_file(dir / "log1") << rerun.output);
  REQUIRE(rerun.exit_code == 0);
  CHECK_THAT(rerun.output, Contains("grid tiny: 8/8 done, 0 failed"));
  for (const auto& [path, when] : finished)
    CHECK(fs::last_write_time(path) == when);
  CHECK_THAT(bcpo_cli("grid status '" + out.string() + "'").output, Contains("8 runs: 8 done"));

  // Each run ends as the same run made alone.
  const bcpo::Grid grid = bcpo::read_grid_json(out);
  for (std::size_t i : {std::size_t{0}, std::size_t{3}, std::size_t{6}}) {
    const bcpo::GridRun& run = grid.runs[i];
    std::string args = "train '" + run.config.string() + "'";
    for (const auto& o : run.train_overrides())
      args += " '" + o + "'";
    const fs::path alone = dir / ("alone" + std::to_string(i));
    REQUIRE(bcpo_cli(args + " --quiet --out '" + alone.string() + "'").exit_code == 0);
    INFO(run.folder.string());
    CHECK(bcpo::test::read_file(alone / "model" / "agent.state") ==
          bcpo::test::read_file(run.folder / "model" / "agent.state"));
    CHECK(bcpo::test::metrics_without_timing(alone / "metrics.csv") ==
          bcpo::test::metrics_without_timing(run.folder / "metrics.csv"));
  }

  // The report: 4 cells of 2 runs each.
  const auto report = bcpo_cli("report '" + out.string() + "' --metric final_eval_return");
  INFO(report.output);
  REQUIRE(report.exit_code == 0);
  CHECK_THAT(report.output, Contains("8 runs in 4 groups") &&
                                Contains("| cartpole_sac, agent.lr=1e-3 | 2 |") &&
                                Contains("| pendulum_sac, agent.lr=3e-4 | 2 |"));
  CHECK(fs::exists(out / "report.csv"));
  CHECK_THAT(bcpo_cli("report '" + out.string() + "' --by config").output,
             Contains("| pendulum_sac | 4 |"));

  // A grid file that would change a started run is refused, naming it.
  std::string changed = tiny_grid(out, 3000);
  changed.replace(changed.find("train.warmup_steps: 200"), 23, "train.warmup_steps: 300");
  const auto refused = bcpo_cli("grid '" + write(dir / "g.yaml", changed).string() + "'");
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.output,
             Contains("already started with another config") && Contains("cartpole_sac__lr=1e-3"));
}

TEST_CASE("grid: a failing run is recorded with its exit code and log, the others go on") {
  const fs::path dir = temp_dir("fail");
  const fs::path out = dir / "out";
  // lr=1e30 makes the critic loss overflow at the first update: the run fails, not the grid.
  std::string text = tiny_grid(out, 600);
  text.replace(text.find("[1e-3, 3e-4]"), 12, "[1e-3, 1e30]");
  text += "max_retries: 1\n";
  const fs::path file = write(dir / "g.yaml", text);
  const auto r = bcpo_cli("grid '" + file.string() + "'");
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("grid tiny: 4/8 done, 4 failed"));
  CHECK_THAT(r.output, Contains("failed: " + (out / "cartpole_sac__lr=1e30" / "seed0").string()));
  const std::string record =
      bcpo::test::read_file(out / "cartpole_sac__lr=1e30" / "seed0" / "grid_run.json");
  CHECK_THAT(record, Contains("\"state\": \"failed\"") && Contains("\"attempts\": 2") &&
                         Contains("\"exit_code\": 1") && Contains("diverged"));
  // The report leaves them out and lists them.
  const auto report = bcpo_cli("report '" + out.string() + "'");
  CHECK_THAT(report.output, Contains("| cartpole_sac, agent.lr=1e30 | 0 |") &&
                                Contains("Not included (4 runs: failed or not finished)") &&
                                Contains("(failed, exit 1)"));
  // Retries used up: a re-run does not start them again.
  const auto again = bcpo_cli("grid '" + file.string() + "'");
  CHECK_THAT(again.output, Contains("4 done, 0 to run, 4 failed for good"));
}

TEST_CASE("every grid shipped in configs/grids passes bcpo grid --dry-run") {
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(BCPO_SOURCE_DIR "/configs/grids")) {
    if (entry.path().extension() != ".yaml")
      continue;
    INFO(entry.path().string());
    const auto r = bcpo_cli("grid '" + entry.path().string() + "' --dry-run");
    CHECK(r.exit_code == 0);
    if (r.exit_code != 0)
      UNSCOPED_INFO(r.output);
    ++checked;
  }
  CHECK(checked >= 2);
}
