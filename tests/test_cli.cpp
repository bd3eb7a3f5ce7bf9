// The `bcpo` program as a user runs it: exit codes and messages.
#include <catch2/catch.hpp>

#include "run_command.hpp"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <thread>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using Result = bcpo::test::CommandResult;

Result run(const std::string& args, const std::string& env = "") {
  return bcpo::test::run_command(env + " '" BCPO_EXE "' " + args);
}

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

// Runs `args`, and checks its exit code and that its output holds every part (an error that
// says what and where).
void check_message(const std::string& args, int exit_code,
                   std::initializer_list<std::string> parts) {
  const Result r = run(args);
  INFO(args << "\n" << r.output);
  CHECK(r.exit_code == exit_code);
  for (const std::string& part : parts)
    CHECK_THAT(r.output, Contains(part));
}

}  // namespace

TEST_CASE("bcpo --version and --help exit 0") {
  const Result version = run("--version");
  CHECK(version.exit_code == 0);
  CHECK_THAT(version.output, Contains("bcpo 0.1.0"));
  const Result help = run("--help");
  CHECK(help.exit_code == 0);
  CHECK_THAT(help.output, Contains("plugins") && Contains("config"));
  CHECK(run("config check --help").exit_code == 0);
}

TEST_CASE("a usage error exits 2") {
  CHECK(run("no-such-command").exit_code == 2);
  CHECK(run("plugins --no-such-flag").exit_code == 2);
}

TEST_CASE("bcpo plugins lists the built plugins with kind, version and library") {
  const Result r = run("plugins");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("context samplers (") && Contains("uniform"));
  CHECK_THAT(r.output, Contains("env backends (") && Contains("native"));
  CHECK_THAT(r.output, Contains("bcpo_uniform.so"));
  const Result json = run("plugins --json");
  REQUIRE(json.exit_code == 0);
  CHECK_THAT(json.output, Contains("\"name\": \"uniform\"") &&
                              Contains("\"kind\": \"context sampler\"") &&
                              Contains("\"key\": \"task\""));
  // Bounds and choices are listed with the keys.
  CHECK_THAT(json.output, Contains("\"expects\": \"a number > 0\""));
  const Result keys = run("plugins --keys");
  REQUIRE(keys.exit_code == 0);
  CHECK_THAT(keys.output, Contains("bins per context feature at the start of training [an "
                                   "integer >= 1]"));
}

TEST_CASE("bcpo plugins fails with the file when a broken plugin is on the path") {
  const Result r =
      run("plugins", "BCPO_PLUGIN_PATH='" BCPO_TEST_PLUGIN_DIR "/../test_plugins/no_entry'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bcpo_no_entry.so") && Contains("no entry symbol"));
}

TEST_CASE("bcpo config check validates the embedded default and prints it resolved") {
  const Result r = run("config check");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output,
             Contains("backend: mujoco") && Contains("sampler: uniform") && Contains("name: kl"));
  // Defaults of the trainer are filled in.
  CHECK_THAT(r.output, Contains("eval_episodes: 10"));
  const Result overridden = run("config check seed=7 env.max_steps=200");
  REQUIRE(overridden.exit_code == 0);
  CHECK_THAT(overridden.output, Contains("seed: 7") && Contains("max_steps: 200"));
}

TEST_CASE("the embedded default is the run of configs/cartpole_bcpo.yaml, its name aside") {
  const Result embedded = run("config check");
  const Result file = run("config check " BCPO_SOURCE_DIR "/configs/cartpole_bcpo.yaml");
  REQUIRE(embedded.exit_code == 0);
  REQUIRE(file.exit_code == 0);
  const auto without_name = [](const std::string& text) {
    REQUIRE(text.rfind("name: ", 0) == 0);
    return text.substr(text.find('\n'));
  };
  CHECK(without_name(embedded.output) == without_name(file.output));
  CHECK_THAT(embedded.output, Contains("encoder_batch_size: 128"));
}

TEST_CASE("bcpo config check reports a bad key with file and line and exits 1") {
  const fs::path file = write_temp("bad_key.yaml",
                                   "name: t\nenv:\n  backend: native\n  task: cartpole\n"
                                   "  max_stpes: 100\n");
  const Result r = run("config check '" + file.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bad_key.yaml:5:3") && Contains("unknown key 'env.max_stpes'") &&
                           Contains("did you mean 'max_steps'?"));
}

TEST_CASE("bcpo config check refuses counts past an int, where a cast would wrap them") {
  const std::string sac = "config check '" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml' ";
  // 2^32 updates per step wrapped to 0 updates; a batch of 2^32 + 64 to a batch of 64.
  for (const char* override :
       {"train.updates_per_step=4294967296", "train.batch_size=4294967360",
        "train.eval_episodes=2147483648", "train.encoder_updates=4294967297"}) {
    const Result r = run(sac + override);
    INFO(override << "\n" << r.output);
    CHECK(r.exit_code == 1);
    const std::string key = std::string(override).substr(0, std::string(override).find('='));
    CHECK_THAT(r.output, Contains("key '" + key + "'") && Contains("is out of range: at most "
                                                                   "2147483647"));
  }
  // A product of steps and updates past 2^63 saturates: still a valid (endless) schedule.
  const Result far = run(sac +
                         "train.total_steps=4611686018427388904 train.updates_per_step=3 "
                         "agent.lr_schedule=linear");
  INFO(far.output);
  CHECK(far.exit_code == 0);
  const Result none = run(sac + "train.total_steps=100 agent.lr_schedule=linear");
  CHECK(none.exit_code == 1);
  CHECK_THAT(none.output, Contains("train.total_steps is at most train.warmup_steps"));
}

TEST_CASE("bcpo config check reads train.eval_grid as the run's end will") {
  const Result r =
      run("config check '" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml' train.eval_grid=0.5:2:0");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("key 'train.eval_grid'") && Contains("the step must be > 0"));
  // Not read when the final evaluation is off.
  CHECK(run("config check '" BCPO_SOURCE_DIR
            "/configs/cartpole_sac.yaml' train.eval_grid=0.5:2:0 train.eval_grid_episodes=0")
            .exit_code == 0);
}

TEST_CASE("bcpo config check reports an unknown backend with the available ones") {
  const fs::path file = write_temp("bad_backend.yaml", "env:\n  backend: mujuco\n  task: hopper\n");
  const Result r = run("config check '" + file.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bad_backend.yaml:2:12") && Contains("env backend") &&
                           Contains("available env backends:") && Contains("native"));
}

TEST_CASE("bcpo config check rejects an override of an unknown key, naming it") {
  const Result r = run("config check train.total_stepz=10");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("train.total_stepz=10") && Contains("did you mean 'total_steps'"));
}

TEST_CASE("bcpo config check on a missing file or a context out of bounds exits 1") {
  const Result missing = run("config check /nonexistent/run.yaml");
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, Contains("/nonexistent/run.yaml") && Contains("not found"));
  const fs::path file = write_temp(
      "bad_context.yaml",
      "env: {backend: native, task: cartpole}\ncontext:\n  train:\n    pole_mass: [-1, 0.2]\n");
  const Result r = run("config check '" + file.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bad_context.yaml:4") && Contains("validity bounds"));
}

TEST_CASE("an override that changes the task checks the context against the new task") {
  // The default's cartpole ranges do not fit the pendulum: the error names the feature.
  const Result r = run("config check env.backend=native env.task=pendulum");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("unknown context feature 'context.train.pole_mass'") &&
                           Contains("features: m, l, g"));
}

TEST_CASE("every config shipped in configs/ passes bcpo config check") {
  int checked = 0;
  for (const auto& entry : fs::recursive_directory_iterator(BCPO_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".yaml")
      continue;
    if (entry.path().parent_path().filename() == "base")
      continue;  // fragments, not runs
    if (entry.path().parent_path().filename() == "grids")
      continue;  // grid files (test_grid checks them)
    INFO(entry.path().string());
    const Result r = run("config check '" + entry.path().string() + "'");
    CHECK(r.exit_code == 0);
    if (r.exit_code != 0)
      UNSCOPED_INFO(r.output);
    ++checked;
  }
  CHECK(checked >= 3);
}

// The benchmarks run and report their figures (speed is not asserted: that is their job).
TEST_CASE("bcpo bench gemm and bench sac report their figures") {
  const Result gemm = run("bench gemm --rows 40 --depth 30 --cols 20 --iterations 2 --repeats 1");
  REQUIRE(gemm.exit_code == 0);
  for (const char* key : {"forward_kernel_gflops: ", "weight_grad_eigen_gflops: ",
                          "input_grad_kernel_gflops: ", "kernel_to_eigen_speed: ", "rows: 40"}) {
    CHECK_THAT(gemm.output, Contains(key));
  }
#if defined(__AVX512F__)
  CHECK_THAT(gemm.output, Contains("kernel_built: 1"));
#endif
  const Result sac = run("bench sac --obs-dim 5 --act-dim 2 --batch 16 --updates 4 --repeats 1");
  REQUIRE(sac.exit_code == 0);
  CHECK_THAT(sac.output, Contains("updates_per_second: ") && Contains("gflop_per_update: ") &&
                             Contains("batch: 16"));
  // --hidden sets the networks' widths: [8, 8] networks at batch 16 are 57600 FLOPs an update.
  const Result small =
      run("bench sac --obs-dim 5 --act-dim 2 --batch 16 --hidden 8,8 --updates 4 "
          "--repeats 1");
  REQUIRE(small.exit_code == 0);
  CHECK_THAT(small.output, Contains("gflop_per_update: 5.76e-05"));
  CHECK(run("bench gemm --rows 0").exit_code != 0);
}

TEST_CASE("bcpo bench cores reports what moving data between the cores costs") {
  const Result cores = run("bench cores --kilobytes 16 --repeats 3 --piece-microseconds 5");
  if (std::thread::hardware_concurrency() < 2) {
    CHECK(cores.exit_code != 0);
    CHECK_THAT(cores.output, Contains("one core"));
    return;
  }
  REQUIRE(cores.exit_code == 0);
  for (const char* key :
       {"kilobytes: 16", "read_own_writes_gbps: ", "read_other_core_writes_gbps: ",
        "write_lines_other_core_read_ns_per_line: ", "pool_split_overhead_microseconds: ",
        "pool_second_piece_on_worker_share: ", "pool_piece_microseconds: 5"}) {
    CHECK_THAT(cores.output, Contains(key));
  }
  // The figures are measurements (their size depends on the machine), but not any number.
  const auto figure = [&](const std::string& key) {
    const auto at = cores.output.find(key + ": ");
    REQUIRE(at != std::string::npos);
    return std::stod(cores.output.substr(at + key.size() + 2));
  };
  for (const char* rate :
       {"read_own_writes_gbps", "read_other_core_writes_gbps", "write_own_lines_gbps",
        "write_lines_other_core_read_gbps", "write_lines_other_core_read_ns_per_line"}) {
    INFO(rate);
    CHECK(figure(rate) > 0);
  }
  const double share = figure("pool_second_piece_on_worker_share");
  CHECK(share >= 0);
  CHECK(share <= 1);
  CHECK(run("bench cores --kilobytes 0").exit_code != 0);
}

TEST_CASE("an error thrown inside a plugin during training exits 1 with its message once") {
  // The exception is made by the agent plugin's code; the plugin is unloaded as the run's objects
  // go away before main prints it (a segfault before error types had their key functions in the
  // core and the trainer's errors were copied at the boundary).
  const fs::path dir = fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid()));
  for (const std::string agent : {"td3", "sac"}) {
    INFO(agent);
    const Result r = run("train " BCPO_SOURCE_DIR "/configs/pendulum_" + agent +
                         ".yaml agent.lr=1e30 --quiet --overwrite --out '" +
                         (dir / ("diverge_" + agent)).string() + "'");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("diverged: lower the learning rate"));
    const auto first = r.output.find("diverged");
    CHECK(r.output.find("diverged", first + 1) == std::string::npos);
  }
  // The other paths seen crashing: a policy output made infinite, an env that blows up.
  const std::string budget = " train.total_steps=1500 train.warmup_steps=1000 --quiet --overwrite";
  const Result std_max =
      run("train " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml agent.log_std_max=1e300" + budget +
          " --out '" + (dir / "log_std").string() + "'");
  CHECK(std_max.exit_code == 1);
  CHECK_THAT(std_max.output, Contains("sac: ") && Contains("became"));
  if (fs::exists(fs::path(BCPO_TEST_PLUGIN_DIR) / "bcpo_mujoco.so")) {
    const Result unstable =
        run("train " BCPO_SOURCE_DIR "/configs/hopper_sac.yaml env.reset_noise_scale=1e300" +
            budget + " --out '" + (dir / "unstable").string() + "'");
    CHECK(unstable.exit_code == 1);
    CHECK_THAT(unstable.output, Contains("mujoco/hopper: the simulation became unstable"));
  }
}

TEST_CASE("inputs that would take unbounded memory are refused before they are read or built") {
  // Not a regular file, a file over the 16 MiB cap, and nested YAML aliases (a 400-byte file
  // expanding to 10^9 values): each an error naming the file, exit 1.
  check_message("config check /dev/zero", 1, {"/dev/zero: config file is not a regular file"});
  const fs::path big = write_temp("big.yaml", "");
  {
    std::ofstream out(big);
    const std::string line = "# " + std::string(1022, 'x') + "\n";
    for (int i = 0; i < 17 * 1024; ++i)
      out << line;
  }
  check_message("config check '" + big.string() + "'", 1,
                {"is 17.0 MiB; config files are limited to 16 MiB"});
  std::string laughs = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 8; ++i) {
    const std::string name = std::string("a").append(std::to_string(i));
    const std::string prev = std::string("*a").append(std::to_string(i - 1));
    laughs.append(name).append(": &").append(name).append(" [").append(prev);
    for (int j = 1; j < 10; ++j)
      laughs.append(", ").append(prev);
    laughs.append("]\n");
  }
  check_message("config check '" + write_temp("laughs.yaml", laughs).string() + "'", 1,
                {"laughs.yaml: expands to more than 1000000 values"});
  // A window longer than an episode, a network over the parameter limit: refused with the key.
  check_message("config check encoder.window=100000", 1,
                {"key 'encoder.window': 100000 steps is longer than an "
                 "episode of cartpole (env time limit 500 steps)"});
  check_message("config check 'agent.actor_hidden=[65536, 65536]'", 1,
                {"agent plugin 'sac'", "over the limit of 64M"});
  // Counts that size the trainer's own allocations, against this machine's memory (config check
  // and train make the same check).
  const fs::path never =
      fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid())) / "never_created";
  for (const std::string& command :
       {std::string("config check"), "train --quiet --out '" + never.string() + "'"}) {
    check_message(command + " train.encoder_batch_size=1000000000", 1,
                  {"key 'train.encoder_batch_size': 1000000000 windows of up to 40 steps per "
                   "encoder update need",
                   "more than this machine's memory"});
    check_message(command + " train.eval_episodes=1000000000", 1,
                  {"key 'train.eval_episodes': 1000000000 evaluation episodes need",
                   "more than this machine's memory"});
  }
  CHECK_FALSE(fs::exists(never));  // refused before the run folder is made
}

#if defined(__SANITIZE_ADDRESS__)
#define BCPO_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BCPO_TEST_UNDER_ASAN 1
#endif
#endif

TEST_CASE("an allocation no check foresees fails with the phase and the keys that sized it") {
#ifdef BCPO_TEST_UNDER_ASAN
  WARN("skipped under AddressSanitizer (its shadow memory does not fit under ulimit -v)");
#else
  // 3 million windows fit the machine as a batch, not as the encoder's activations: the first
  // encoder update (the pre-training at the end of the warm-up) runs out of the 3 GiB allowed.
  const fs::path dir = fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid()));
  const Result r =
      run("train train.encoder_batch_size=3000000 train.total_steps=1100 "
          "train.warmup_steps=1000 train.warmup_episodes=0 --quiet --overwrite "
          "--out '" +
              (dir / "out_of_memory").string() + "'",
          "ulimit -v 3000000;");
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("out of memory at step 1000 during an encoder update "
                                "(train.encoder_batch_size = 3000000 windows of 10 steps"));
  CHECK_THAT(r.output, !Contains("bad_alloc"));
  CHECK_FALSE(fs::exists(dir / "out_of_memory" / "summary.json"));
#endif
}

TEST_CASE("inputs once accepted silently are refused with what and where") {
  // A defaults entry that is a folder, or a file without keys.
  const fs::path empty = write_temp("empty_defaults.yaml", "# nothing\n");
  check_message(
      "config check '" + write_temp("with_folder.yaml", "defaults: [/tmp]\n").string() + "'", 1,
      {"with_folder.yaml:1:12: defaults entry '/tmp'", "is a folder"});
  check_message("config check '" +
                    write_temp("with_empty.yaml", "defaults: [empty_defaults.yaml]\n").string() +
                    "'",
                1, {"defaults file 'empty_defaults.yaml'", "has no keys", empty.string()});
  // The same key twice on the command line; a run name that is a path.
  check_message("config check agent.lr=1e-3 agent.lr=2e-3", 1,
                {"'agent.lr=1e-3' and 'agent.lr=2e-3' both set 'agent.lr'"});
  check_message("config check name=../../escape", 1,
                {"key 'name': '../../escape' is not a plain run name"});
  // config check makes train's cross-key checks.
  check_message("config check train.batch_size=5000 train.warmup_steps=100", 1,
                {"raise train.warmup_steps or lower train.batch_size"});
  // An empty --out is not "no --out".
  const Result out = run("train train.total_steps=10 --out ''");
  CHECK(out.exit_code != 0);
  CHECK_THAT(out.output, Contains("--out: an empty folder name"));
  // A folder with other files than a run's (a config folder, the working directory) is not
  // trained into: the run's files would be mixed with them.
  const fs::path foreign =
      fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid())) / "foreign";
  fs::create_directories(foreign);
  std::ofstream(foreign / "hopper.yaml") << "name: mine\n";
  const Result mixed = run("train train.total_steps=10 agent.lr_schedule=constant --quiet --out '" +
                           foreign.string() + "'");
  CHECK(mixed.exit_code == 1);
  CHECK_THAT(mixed.output, Contains("holds files that are not a run's (hopper.yaml)"));
  CHECK_FALSE(fs::exists(foreign / "config.yaml"));
  // Nor is an empty config file name (an unset $CONFIG) the embedded default.
  for (const char* command : {"train '' train.total_steps=10", "config check ''"}) {
    const Result empty = run(command);
    INFO(command);
    CHECK(empty.exit_code == 2);
    CHECK_THAT(empty.output, Contains("config: an empty file name"));
  }
}

TEST_CASE("a run folder has one writer, and an interrupted run is not trained over") {
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_cli_" + std::to_string(::getpid())) / "one_writer";
  fs::remove_all(dir);
  fs::create_directories(dir.parent_path());
  const std::string run_args = "train " BCPO_SOURCE_DIR
                               "/configs/pendulum_sac.yaml train.total_steps=200000 "
                               "train.warmup_steps=200 train.checkpoint_every=200 "
                               "agent.actor_hidden=[32,32] agent.critic_hidden=[32,32] --quiet "
                               "--out '" +
                               dir.string() + "'";
  // A second training into the folder while the first runs: refused, naming the first's pid;
  // then the first is stopped (SIGTERM: checkpoint, exit 143).
  const std::string both =
      "'" BCPO_EXE "' " + run_args + " >'" + dir.string() +
      ".first' 2>&1 & first=$!; for i in $(seq 500); do [ -s '" + dir.string() +
      "/checkpoint.bcpo' ] && break; sleep 0.02; done; '" BCPO_EXE "' " + run_args +
      " --overwrite; echo \"second=$? first_pid=$first\"; kill -TERM $first; wait $first; "
      "echo \"first=$?\"";
  const Result r = bcpo::test::run_command("(" + both + ")");
  INFO(r.output);
  CHECK_THAT(r.output, Contains("another bcpo (pid ") && Contains("is writing this run folder"));
  CHECK_THAT(r.output, Contains("second=1") && Contains("first=143"));

  // A folder with only a checkpoint (stopped early) is not trained over without a word.
  REQUIRE(fs::exists(dir / "checkpoint.bcpo"));
  fs::remove(dir / "metrics.csv");
  fs::remove(dir / "config.yaml");
  check_message(run_args, 1, {"already holds a run (checkpoint.bcpo)", "bcpo train --resume"});
}

TEST_CASE("usage and input mistakes get messages that say what is wrong") {
  check_message("trian", 2,
                {"unknown command 'trian'; did you mean 'train'?", "commands: bench, config"});
  check_message("--frob", 2, {"unknown option '--frob'"});
  check_message("bench sac --batch 0", 2, {"--batch: must be > 0, got 0"});
  check_message("bench td3 --hidden 64,6x4", 2,
                {"--hidden: '6x4' is not a positive width (expected e.g. 256,256)"});
  check_message("env cartpole --backend native --seed -1", 2,
                {"--seed: must be a decimal integer in [0, 18446744073709551615], got '-1'"});
  // Past 64 bits (CLI11 saturated it), or hexadecimal (a config's seed: refuses it).
  check_message("env cartpole --backend native --seed 99999999999999999999999999", 2,
                {"--seed: must be a decimal integer", "got '99999999999999999999999999'"});
  check_message("env cartpole --backend native --seed 0x10", 2, {"got '0x10'"});
  // Sizes no check foresaw: out of memory said as such, not "unexpected failure".
  // (Refused before allocating: an allocation that large aborts under AddressSanitizer.)
  check_message(
      "bench gemm --rows 2000000000 --depth 2000000000 --cols 1 --repeats 1", 1,
      {"error: bench gemm: --rows 2000000000 --depth 2000000000 --cols 1 need", "GiB of memory"});
  check_message("env cartpole --backend native pole_mass=0.1 pole_mass=0.2", 1,
                {"context feature 'pole_mass' is given twice"});
  check_message(
      "config check '" + write_temp("tab.yaml", "name: x\nagent:\n\tlr: 1\n").string() + "'", 1,
      {"tab.yaml:3", "line 3 is indented with a tab"});
  // A plugin folder the config names that is not there: a warning naming it.
  check_message("config check '" +
                    write_temp("missing_plugins.yaml",
                               "defaults: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml]\n"
                               "plugin_path: [/nonexistent/bcpo_plugins]\n")
                        .string() +
                    "'",
                0,
                {"warning: plugin folder /nonexistent/bcpo_plugins "
                 "(plugin_path of the config) does not exist"});
}
