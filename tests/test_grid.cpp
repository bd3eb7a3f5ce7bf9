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
#include "bcpo/slurm.hpp"
#include "message_of.hpp"
#include "run_command.hpp"
#include "tiny_grid.hpp"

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

using bcpo::test::tiny_grid;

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

TEST_CASE("grid: a zip group's rows are named for reports, by their labels or their values") {
  const fs::path dir = temp_dir("zip_labels");
  const std::string head = "name: g\nout: " + (dir / "out").string() +
                           "\nconfigs: [" BCPO_SOURCE_DIR
                           "/configs/cartpole_sac.yaml]\n"
                           "axes: {agent.lr: [1e-3, 3e-4]}\nseeds: [0]\n";
  const bcpo::Grid unlabelled = bcpo::load_grid(write(
      dir / "plain.yaml",
      head + "zip:\n  budget: {train.total_steps: [1000, 2000], train.eval_every: [500, 1000]}\n"));
  CHECK(unlabelled.zip_names == std::vector<std::string>{"budget"});
  using Rows = std::vector<std::pair<std::string, std::string>>;
  CHECK(unlabelled.runs[0].zip_rows == Rows{{"budget", "1000/500"}});
  CHECK(unlabelled.runs[1].zip_rows == Rows{{"budget", "2000/1000"}});

  const fs::path file = write(dir / "g.yaml", head +
                                                  "zip:\n  budget:\n    labels: [short, long]\n"
                                                  "    train.total_steps: [1000, 2000]\n"
                                                  "    train.eval_every: [500, 1000]\n");
  const bcpo::Grid grid = bcpo::load_grid(file);
  REQUIRE(grid.runs.size() == 4);
  // The labels name rows only: the keys, overrides and folders are those of the plain grid.
  CHECK(grid.axis_keys == unlabelled.axis_keys);
  for (std::size_t i = 0; i < grid.runs.size(); ++i) {
    CHECK(grid.runs[i].overrides == unlabelled.runs[i].overrides);
    CHECK(grid.runs[i].folder == unlabelled.runs[i].folder);
  }
  CHECK(grid.runs[0].zip_rows == Rows{{"budget", "short"}});
  CHECK(grid.runs[3].zip_rows == Rows{{"budget", "long"}});
  // grid.json keeps them.
  bcpo::write_grid_json(grid);
  const bcpo::Grid table = bcpo::read_grid_json(grid.out);
  CHECK(table.zip_names == grid.zip_names);
  for (std::size_t i = 0; i < grid.runs.size(); ++i)
    CHECK(table.runs[i].zip_rows == grid.runs[i].zip_rows);

  // bcpo report groups by a zip group (no run has finished: every group has 0 runs).
  const auto by_budget =
      bcpo_cli("report '" + grid.out.string() + "' --by budget --no-figures --metric wall_seconds");
  INFO(by_budget.output);
  REQUIRE(by_budget.exit_code == 0);
  CHECK_THAT(by_budget.output, Contains("| budget=short | 0 |") &&
                                   Contains("| budget=long | 0 |") && Contains("in 2 groups"));
  const auto unknown = bcpo_cli("report '" + grid.out.string() + "' --by budgets --no-figures");
  CHECK(unknown.exit_code != 0);
  CHECK_THAT(unknown.output,
             Contains("--by budgets: not an axis or zip group") && Contains("budget (zip group)"));
  // A table written before zip groups were recorded says how to rewrite it.
  std::string old_table = bcpo::test::read_file(grid.out / "grid.json");
  old_table.erase(old_table.find("  \"zips\""), std::string("  \"zips\": [\"budget\"],\n").size());
  write(grid.out / "grid.json", old_table);
  const auto old = bcpo_cli("report '" + grid.out.string() + "' --by budget --no-figures");
  CHECK(old.exit_code != 0);
  CHECK_THAT(old.output, Contains("`bcpo grid GRID_FILE --table-only` rewrites it"));
  // --table-only rewrites the table (with its rows) and runs nothing.
  const auto rewritten = bcpo_cli("grid '" + file.string() + "' --table-only");
  INFO(rewritten.output);
  REQUIRE(rewritten.exit_code == 0);
  CHECK_THAT(rewritten.output, Contains("(4 runs, 0 done); ran nothing"));
  CHECK(bcpo::read_grid_json(grid.out).zip_names == std::vector<std::string>{"budget"});
  for (const auto& run : grid.runs)
    CHECK_FALSE(fs::exists(run.folder));
  CHECK(bcpo_cli("report '" + grid.out.string() + "' --by budget --no-figures").exit_code == 0);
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
  CHECK_THAT(message("zip:\n  b: {labels: [x], train.total_steps: [1, 2]}\n"),
             Contains("g.yaml:4") && Contains("'zip.b.labels': 1 labels for 2 rows"));
  CHECK_THAT(message("zip:\n  b: {labels: [x, x], train.total_steps: [1, 2]}\n"),
             Contains("'zip.b.labels': 'x' names two rows"));
  CHECK_THAT(message("zip:\n  b: {labels: [x]}\n"), Contains("no dotted keys besides 'labels'"));
  CHECK_THAT(message("seeds: [1, 1]\n"), Contains("would share the folder"));
  CHECK_THAT(message("launcher: {name: pbs}\n"), Contains("unknown launcher 'pbs'"));
  CHECK_THAT(message("out: ''\n"), Contains("g.yaml:3") && Contains("key 'out': an empty folder"));
  const auto named = [&](const std::string& name) {
    const fs::path file =
        write(dir / "n.yaml",
              "name: " + name + "\nconfigs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml]\n");
    return bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(file); });
  };
  CHECK_THAT(named("../../x"), Contains("n.yaml:1") && Contains("not a plain grid name"));
  CHECK_THAT(named("''"), Contains("not a plain grid name"));
  const fs::path missing = write(dir / "m.yaml", "name: g\nconfigs: [nope.yaml]\n");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(missing); }),
             Contains("m.yaml:2") && Contains("config file not found"));
}

TEST_CASE("grid: a damaged grid.json is refused, never read as another table") {
  const fs::path dir = temp_dir("damaged_table");
  const bcpo::Grid grid = bcpo::load_grid(
      write(dir / "g.yaml", "name: g\nout: " + (dir / "out").string() +
                                "\nconfigs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml]\n"
                                "axes: {agent.lr: [1e-3, 3e-4]}\nseeds: [0, 1]\n"));
  bcpo::write_grid_json(grid);
  const std::string table = bcpo::test::read_file(grid.out / "grid.json");
  const auto refusal = [&](const std::string& from, const std::string& to) {
    std::string edited = table;
    const auto at = edited.find(from);
    REQUIRE(at != std::string::npos);
    edited.replace(at, from.size(), to);
    write(grid.out / "grid.json", edited);
    return bcpo::test::message_of<std::exception>([&] { bcpo::read_grid_json(grid.out); });
  };
  const std::string run0 = grid.runs[0].folder.string();
  CHECK_THAT(refusal("\"max_retries\": 0,", ""), Contains("'max_retries' is missing"));
  CHECK_THAT(refusal("\"seed\": 0,", ""), Contains("'seed' is missing or not an integer"));
  CHECK_THAT(refusal("\"seed\": 0,", "\"seed\": \"x\","), Contains("'seed' is missing"));
  CHECK_THAT(refusal("\"seed\": 0,", "\"seed\": 1e30,"), Contains("'seed' is missing"));
  CHECK_THAT(refusal("\"folder\": \"" + run0 + "\"", "\"folder\": \"/etc\""),
             Contains("has the folder /etc, not <out>/<cell>/seed<seed>"));
  CHECK_THAT(refusal("\"cell\": \"" + grid.runs[0].cell + "\"", "\"cell\": \"..\""),
             Contains("not <out>/<cell>/seed<seed>"));
  // Run 1 made a copy of run 0.
  const std::string run1 = grid.runs[1].folder.string();
  CHECK_THAT(
      refusal("\"seed\": 1, \"cell\": \"" + grid.runs[1].cell + "\", \"folder\": \"" + run1 + "\"",
              "\"seed\": 0, \"cell\": \"" + grid.runs[1].cell + "\", \"folder\": \"" + run0 + "\""),
      Contains("two runs share the folder"));
  const auto runs_at = table.find("\"runs\": [");
  CHECK_THAT(refusal(table.substr(runs_at), "\"runs\": []}"), Contains("an empty 'runs' list"));
  // The tools that read it say so and exit 1, without a crash.
  const auto status = bcpo_cli("grid status '" + grid.out.string() + "'");
  CHECK(status.exit_code == 1);
  CHECK_THAT(status.output, Contains("grid.json") && Contains("not a grid table written by"));
  // The table as written still reads.
  write(grid.out / "grid.json", table);
  CHECK(bcpo::read_grid_json(grid.out).runs.size() == 4);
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

TEST_CASE("grid: the slurm launcher section is checked key by key, with file and line") {
  const fs::path dir = temp_dir("slurm_keys");
  const std::string head = "name: g\nconfigs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml]\n";
  const auto message = [&](const std::string& launcher) {
    const fs::path file = write(dir / "g.yaml", head + "launcher:\n  name: slurm\n" + launcher);
    return bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(file); });
  };
  CHECK_THAT(message("  jobs: 2\n"),
             Contains("g.yaml:5") && Contains("unknown key 'launcher.jobs'"));
  CHECK_THAT(message("  time: 4 hours\n"), Contains("g.yaml:5") && Contains("launcher.time"));
  CHECK_THAT(message("  time: '4:00:00:00'\n"), Contains("expected a Slurm time"));
  CHECK_THAT(message("  time: '2:00'\n"),
             Contains("launcher.signal_grace") && Contains("120 s is not shorter"));
  CHECK_THAT(message("  mem: 4 GB\n"), Contains("launcher.mem"));
  CHECK_THAT(message("  mem: 4GB\n"), Contains("expected a size such as 4096 or 4G"));
  CHECK_THAT(message("  partition: \"gpu\\nrm -rf /\"\n"), Contains("launcher.partition"));
  CHECK_THAT(message("  sbatch: [exclusive]\n"), Contains("one sbatch option starting with '-'"));
  CHECK_THAT(message("  cpus_per_task: 0\n"), Contains("launcher.cpus_per_task"));
  CHECK_THAT(message("  program: bin/bcpo\n"), Contains("expected an absolute path"));
  // The local launcher has keys of its own.
  const fs::path local = write(dir / "l.yaml", head + "launcher: {name: local, max_parallel: 2}\n");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(local); }),
             Contains("unknown key 'launcher.max_parallel'"));

  const fs::path good = write(dir / "ok.yaml", head +
                                                   "launcher: {name: slurm, time: '1-12:00:00', "
                                                   "mem: 4G, partition: cpu, max_parallel: 3, "
                                                   "signal_grace: 300, sbatch: [--exclusive]}\n");
  const bcpo::Grid grid = bcpo::load_grid(good);
  CHECK(grid.launcher.slurm.time == "1-12:00:00");
  CHECK(grid.launcher.slurm.max_parallel == 3);
  const std::string script = bcpo::slurm::batch_script(grid, "/opt/it's/bcpo");
  CHECK_THAT(script,
             Contains("#SBATCH --time=1-12:00:00\n") && Contains("#SBATCH --mem=4G\n") &&
                 Contains("#SBATCH --partition=cpu\n") &&
                 Contains("#SBATCH --signal=B:TERM@300\n") && Contains("#SBATCH --requeue\n") &&
                 Contains("#SBATCH --open-mode=append\n") && Contains("#SBATCH --exclusive\n") &&
                 Contains("exec '/opt/it'\\''s/bcpo' grid run-task") &&
                 Contains("--scheduler slurm"));
  CHECK_THAT(script, !Contains("--account") && !Contains("--qos"));
}

TEST_CASE("grid: launcher.KEY=VALUE from the command line changes the launcher, nothing else") {
  const fs::path dir = temp_dir("launcher_overrides");
  const fs::path file = write(dir / "g.yaml", "name: g\nconfigs: [" BCPO_SOURCE_DIR
                                              "/configs/cartpole_sac.yaml]\n"
                                              "launcher: {name: local, jobs: 2}\n");
  CHECK(bcpo::load_grid(file).launcher.jobs == 2);
  CHECK(bcpo::load_grid(file, {"launcher.jobs=1"}).launcher.jobs == 1);
  // Another launcher starts from its own defaults: the file's local keys do not carry over.
  const bcpo::Grid slurm = bcpo::load_grid(
      file, {"launcher.name=slurm", "launcher.partition=cpu", "launcher.time=02:00:00"});
  CHECK(slurm.launcher.name == "slurm");
  CHECK(slurm.launcher.slurm.partition == "cpu");
  CHECK(slurm.launcher.slurm.time == "02:00:00");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] {
               bcpo::load_grid(file, {"launcher.name=slurm", "launcher.jobs=2"});
             }),
             Contains("unknown key 'launcher.jobs'"));
  CHECK_THAT(bcpo::test::message_of<std::exception>(
                 [&] { bcpo::load_grid(file, {"train.total_steps=10"}); }),
             Contains("train.total_steps=10") && Contains("only launcher.KEY=VALUE"));
  CHECK_THAT(
      bcpo::test::message_of<std::exception>([&] { bcpo::load_grid(file, {"launcher.name=pbs"}); }),
      Contains("unknown launcher 'pbs'"));
  // Through the command: the dry run lists the same runs, with the launcher it would use.
  const auto r = bcpo::test::run_command("'" BCPO_EXE "' grid '" + file.string() +
                                         "' launcher.jobs=1 --dry-run");
  INFO(r.output);
  CHECK(r.exit_code == 0);
  const auto bad =
      bcpo::test::run_command("'" BCPO_EXE "' grid '" + file.string() + "' agent.lr=1 --dry-run");
  CHECK(bad.exit_code != 0);
  CHECK_THAT(bad.output, Contains("only launcher.KEY=VALUE"));
}

TEST_CASE("grid: slurm arrays list the runs to submit and split at MaxArraySize") {
  using bcpo::slurm::split_arrays;
  CHECK(bcpo::slurm::array_ranges({0, 1, 2, 3, 5, 7, 8, 9}) == "0-3,5,7-9");
  CHECK(bcpo::slurm::array_ranges({4}) == "4");
  const auto one = split_arrays({0, 1, 2, 3, 4, 5, 6, 7}, 1001, 2);
  REQUIRE(one.size() == 1);
  CHECK(one[0].spec == "0-7%2");
  // 2500 runs, some done, at MaxArraySize 1000: task ids stay below 1000, offsets add back.
  std::vector<std::size_t> runs;
  for (std::size_t i = 0; i < 2500; ++i) {
    if (i != 3 && i != 1500)
      runs.push_back(i);
  }
  const auto three = split_arrays(runs, 1000, 0);
  REQUIRE(three.size() == 3);
  CHECK(three[0].offset == 0);
  CHECK(three[0].spec == "0-2,4-999");
  CHECK(three[1].offset == 1000);
  CHECK(three[1].spec == "0-499,501-999");
  CHECK(three[2].offset == 2000);
  CHECK(three[2].spec == "0-499");
  CHECK(three[0].runs + three[1].runs + three[2].runs == runs.size());
  // Only the tail left: one array, at its own offset.
  const auto tail = split_arrays({2498, 2499}, 1000, 4);
  REQUIRE(tail.size() == 1);
  CHECK(tail[0].offset == 2000);
  CHECK(tail[0].spec == "498-499%4");

  // squeue lines map back to runs through the submissions' offsets; other jobs are ignored.
  const auto queue = bcpo::slurm::parse_squeue(
      "41|0|RUNNING|None\n41|7|PENDING|JobArrayTaskLimit\n42|3|PENDING|BeginTime\n"
      "99|1|RUNNING|None\n43|N/A|RUNNING|None\n");
  REQUIRE(queue.size() == 4);
  const auto tasks = bcpo::slurm::grid_tasks({{"41", 0, "0-999"}, {"42", 1000, "0-5"}}, queue);
  REQUIRE(tasks.size() == 3);
  CHECK(tasks.at(0).state == "RUNNING");
  CHECK(tasks.at(7).reason == "JobArrayTaskLimit");
  CHECK(tasks.at(1003).state == "PENDING");
  CHECK(bcpo::slurm::parse_max_array_size("MaxArraySize            = 1001\nMaxJobCount = 5\n") ==
        1001);
}

TEST_CASE("grid: without a reachable scheduler the slurm launcher says so and submits nothing") {
  const fs::path dir = temp_dir("no_slurm");
  const fs::path out = dir / "out";
  const fs::path file = write(
      dir / "g.yaml", tiny_grid(out, 600, "{name: slurm, max_array_size: 3, max_parallel: 2}"));
  // The dry run needs no scheduler: it shows the script and the arrays it would submit.
  const auto dry = bcpo_cli("grid '" + file.string() + "' --dry-run");
  INFO(dry.output);
  CHECK(dry.exit_code == 0);
  CHECK_THAT(dry.output, Contains("#SBATCH --requeue") &&
                             Contains("would submit: sbatch --array=0-2%2") &&
                             Contains("grid.sbatch 6   (2 runs)"));
  const auto r =
      bcpo::test::run_command("PATH=/nonexistent '" BCPO_EXE "' grid '" + file.string() + "'");
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("cannot reach the scheduler") && Contains("squeue"));
  CHECK_FALSE(fs::exists(out / "slurm" / "jobs.json"));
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
  // First one table of every metric's median per group, then a section per metric.
  CHECK_THAT(report.output, Contains("## Median [95% CI] of each metric\n\n| group | runs | "
                                     "final_eval_return |\n|---|---|---|\n"));
  CHECK(report.output.find("## Median [95% CI]") < report.output.find("## final_eval_return"));
  CHECK(fs::exists(out / "report.csv"));
  // Its figures: learning curves and OOD return per cell, performance profiles over runs.
  for (const char* png : {"learning_curves.png", "ood_vs_context.png", "performance_profile.png"}) {
    INFO(png);
    CHECK(fs::file_size(out / "figures" / png) > 1000);
    CHECK_THAT(report.output, Contains(std::string("](figures/") + png + ")"));
  }
  CHECK_THAT(bcpo::test::read_file(out / "figures" / "groups.json"),
             Contains("\"label\": \"cartpole_sac, agent.lr=1e-3\"") && Contains("seed1"));
  fs::remove_all(out / "figures");
  // A metric no run has (a typo) is an error that lists theirs, and the report stays.
  const std::string report_md = bcpo::test::read_file(out / "report.md");
  const auto typo = bcpo_cli("report '" + out.string() + "' --metric final_eval_retrun");
  CHECK(typo.exit_code == 1);
  CHECK_THAT(typo.output, Contains("--metric final_eval_retrun: no finished run of the grid has "
                                   "it; they have: ") &&
                              Contains("final_eval_return"));
  CHECK(bcpo::test::read_file(out / "report.md") == report_md);
  const auto by_config = bcpo_cli("report '" + out.string() + "' --by config --no-figures");
  CHECK_THAT(by_config.output, Contains("| pendulum_sac | 4 |") && !Contains("## Figures"));
  CHECK_FALSE(fs::exists(out / "figures"));

  // A third seed of one cell, run as a grid of its own, pools with the first grid's runs of that
  // cell in a report over both folders (written to --out); a run in both is refused, as is a
  // cell the two grids ran with other overrides.
  const fs::path more_out = dir / "more";
  std::string more = tiny_grid(more_out, 3000);
  more.replace(more.find("name: tiny"), 10, "name: tiny_more");
  more.replace(more.find(", " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml"),
               std::string(", " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml").size(), "");
  more.replace(more.find("agent.lr: [1e-3, 3e-4]"), 22, "agent.lr: [1e-3]");
  more.replace(more.find("seeds: [0, 1]"), 13, "seeds: [2]");
  REQUIRE(bcpo_cli("grid '" + write(dir / "more.yaml", more).string() + "'").exit_code == 0);
  const fs::path both = dir / "both";
  const std::string both_args = "report '" + out.string() + "' '" + more_out.string() +
                                "' --no-figures --metric final_eval_return";
  const std::string own_report = bcpo::test::read_file(out / "report.md");
  const auto pooled = bcpo_cli(both_args + " --out '" + both.string() + "'");
  INFO(pooled.output);
  REQUIRE(pooled.exit_code == 0);
  CHECK_THAT(pooled.output, Contains("# Report: grids tiny, tiny_more") &&
                                Contains("9 runs in 4 groups") &&
                                Contains("| cartpole_sac, agent.lr=1e-3 | 3 |") &&
                                Contains("| cartpole_sac, agent.lr=3e-4 | 2 |"));
  CHECK(fs::exists(both / "report.md"));
  CHECK(bcpo::test::read_file(out / "report.md") == own_report);  // the grids' own are kept
  const auto no_out = bcpo_cli(both_args);
  CHECK(no_out.exit_code == 1);
  CHECK_THAT(no_out.output, Contains("2 grid folders: --out DIR"));
  const auto twice = bcpo_cli("report '" + out.string() + "' '" + out.string() +
                              "' --no-figures --out '" + both.string() + "'");
  CHECK(twice.exit_code == 1);
  CHECK_THAT(twice.output, Contains("cartpole_sac__lr=1e-3 seed 0 is in two of the grids") &&
                               Contains("a run counts once"));
  std::string longer = more;
  longer.replace(longer.find("train.total_steps: 3000"), 23, "train.total_steps: 3500");
  longer.replace(longer.find(more_out.string()), more_out.string().size(),
                 (dir / "longer").string());
  REQUIRE(bcpo_cli("grid '" + write(dir / "longer.yaml", longer).string() + "' --table-only")
              .exit_code == 0);
  const auto differs = bcpo_cli("report '" + out.string() + "' '" + (dir / "longer").string() +
                                "' --no-figures --out '" + both.string() + "'");
  CHECK(differs.exit_code == 1);
  CHECK_THAT(differs.output, Contains("cell cartpole_sac__lr=1e-3 differs between") &&
                                 Contains("train.total_steps=3500"));
  // One grid with --out: the report goes there, the grid's own stays.
  const auto elsewhere =
      bcpo_cli("report '" + out.string() + "' --no-figures --metric final_eval_return --out '" +
               (dir / "single").string() + "'");
  CHECK(elsewhere.exit_code == 0);
  CHECK_THAT(bcpo::test::read_file(dir / "single" / "report.md"),
             Contains("# Report: grid tiny\n") && Contains("8 runs in 4 groups"));
  CHECK(bcpo::test::read_file(out / "report.md") == own_report);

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

  // A finished run whose summary.json was emptied afterwards is not counted as done, nor
  // trained again over what is left of it: status, the launcher and the report say so.
  const fs::path emptied = out / "cartpole_sac__lr=1e-3" / "seed0";
  std::ofstream(emptied / "summary.json", std::ios::trunc).close();
  const auto status = bcpo_cli("grid status '" + out.string() + "'");
  INFO(status.output);
  CHECK_THAT(status.output, Contains("8 runs: 3 done") &&
                                Contains((emptied / "summary.json").string() +
                                         ": unreadable: not a summary written by bcpo train"));
  CHECK_THAT(bcpo_cli("grid '" + file.string() + "'").output,
             Contains("3 done, 0 to run, 5 failed for good"));
  CHECK_THAT(bcpo_cli("report '" + out.string() + "'").output,
             Contains(emptied.string() + " (failed: its summary.json is empty or damaged)"));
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
