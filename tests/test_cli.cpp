// The `bcpo` program as a user runs it: exit codes and messages.
#include <catch2/catch.hpp>

#include "run_command.hpp"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>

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

TEST_CASE("bcpo config check reports a bad key with file and line and exits 1") {
  const fs::path file = write_temp("bad_key.yaml",
                                   "name: t\nenv:\n  backend: native\n  task: cartpole\n"
                                   "  max_stpes: 100\n");
  const Result r = run("config check '" + file.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bad_key.yaml:5:3") && Contains("unknown key 'env.max_stpes'") &&
                           Contains("did you mean 'max_steps'?"));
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
  CHECK(run("bench gemm --rows 0").exit_code != 0);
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
