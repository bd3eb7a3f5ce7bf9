// `bcpo train` end to end on short runs: the run folder, determinism, and refusals.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

struct Result {
  int exit_code = -1;
  std::string output;
};

Result run(const std::string& args) {
  const std::string command = "'" BCPO_EXE "' " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  Result r;
  std::array<char, 4096> buffer{};
  while (std::fgets(buffer.data(), buffer.size(), pipe) != nullptr)
    r.output += buffer.data();
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path temp_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_train_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  return dir;
}

const std::string kShort = " " BCPO_SOURCE_DIR
                           "/configs/pendulum_sac.yaml train.total_steps=700 train.warmup_steps=200"
                           " train.batch_size=64 train.eval_every=0 train.eval_episodes=2 --quiet";

}  // namespace

TEST_CASE("bcpo train writes the resolved config, a metrics row per episode and a summary") {
  const fs::path dir = temp_dir("basic");
  const Result r = run("train" + kShort + " --out '" + dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("final_eval_return:"));
  const std::string config = read(dir / "config.yaml");
  CHECK_THAT(config,
             Contains("name: sac") && Contains("total_steps: 700") && Contains("gamma: 0.99"));
  const std::string metrics = read(dir / "metrics.csv");
  CHECK_THAT(metrics, Contains("step,episode,return,length,context_m,context_l,context_g,"
                               "steps_per_second,updates,critic_loss,actor_loss,alpha"));
  // 700 steps of 200-step episodes: 3 complete episodes.
  CHECK(std::count(metrics.begin(), metrics.end(), '\n') == 1 + 3);
  const std::string summary = read(dir / "summary.json");
  CHECK_THAT(summary, Contains("\"total_steps\": 700") && Contains("\"wall_seconds\"") &&
                          Contains("\"final_eval_return\"") && Contains("\"eval_returns\": ["));
  CHECK_THAT(summary, Contains("\"updates\": 501"));
}

TEST_CASE("the same seed gives the same run; another seed another") {
  const fs::path da = temp_dir("a"), db = temp_dir("b"), dc = temp_dir("c");
  const Result a = run("train" + kShort + " --out '" + da.string() + "'");
  const Result b = run("train" + kShort + " --out '" + db.string() + "'");
  const Result c = run("train" + kShort + " seed=1 --out '" + dc.string() + "'");
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  REQUIRE(c.exit_code == 0);
  const auto returns = [](const fs::path& dir) {
    std::string text = read(dir / "summary.json");
    return text.substr(text.find("\"eval_returns\""), 80);
  };
  CHECK(returns(da) == returns(db));
  CHECK(returns(da) != returns(dc));
  // Every episode's return matches too, not only the final evaluation.
  CHECK(read(da / "metrics.csv").substr(0, 400).find(",return,") != std::string::npos);
  const auto returns_column = [](const fs::path& dir) {
    std::stringstream lines(read(dir / "metrics.csv"));
    std::string line, out;
    std::getline(lines, line);
    while (std::getline(lines, line)) {
      std::stringstream cells(line);
      std::string cell;
      for (int i = 0; i < 3; ++i)
        std::getline(cells, cell, ',');
      out += cell + ";";
    }
    return out;
  };
  CHECK(returns_column(da) == returns_column(db));
}

TEST_CASE("bcpo train refuses a batch larger than the buffer at the first update") {
  const fs::path dir = temp_dir("batch");
  const Result r = run("train " BCPO_SOURCE_DIR
                       "/configs/pendulum_sac.yaml train.warmup_steps=50"
                       " train.batch_size=64 --quiet --out '" +
                       dir.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output,
             Contains("train.batch_size") && Contains("larger than the buffer's content"));
  CHECK_FALSE(fs::exists(dir));
}

TEST_CASE("bcpo train refuses invalid hyperparameters by key") {
  CHECK_THAT(run("train " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml agent.lr=0 --quiet").output,
             Contains("agent.lr") && Contains("> 0"));
  CHECK_THAT(
      run("train " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml agent.tau=1.5 --quiet").output,
      Contains("agent.tau") && Contains("(0, 1]"));
  CHECK(run("train " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml agent.tau=0 --quiet").exit_code ==
        1);
}

TEST_CASE("bcpo train will not overwrite a run unless told to") {
  const fs::path dir = temp_dir("twice");
  REQUIRE(run("train" + kShort + " --out '" + dir.string() + "'").exit_code == 0);
  const Result again = run("train" + kShort + " --out '" + dir.string() + "'");
  CHECK(again.exit_code == 1);
  CHECK_THAT(again.output, Contains("already holds a run") && Contains("--overwrite"));
  CHECK(run("train" + kShort + " --overwrite --out '" + dir.string() + "'").exit_code == 0);
}

TEST_CASE("a config without an agent cannot train") {
  const Result r = run("train " BCPO_SOURCE_DIR "/configs/pendulum_native.yaml --quiet --out '" +
                       temp_dir("noagent").string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("no 'agent' section"));
}

#ifdef BCPO_HAS_MUJOCO
TEST_CASE("bcpo train runs SAC on MuJoCo Hopper end to end") {
  const fs::path dir = temp_dir("hopper");
  const Result r = run("train " BCPO_SOURCE_DIR
                       "/configs/hopper_sac.yaml train.total_steps=3000"
                       " train.warmup_steps=1000 train.eval_every=0 train.eval_episodes=1"
                       " --quiet --out '" +
                       dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(read(dir / "summary.json"), Contains("\"total_steps\": 3000"));
  CHECK_THAT(read(dir / "metrics.csv"), Contains("context_kappa"));
}
#endif

TEST_CASE("bcpo train runs the oracle and dr baselines; window encoders are refused clearly") {
  const std::string cartpole = " " BCPO_SOURCE_DIR
                               "/configs/cartpole_sac.yaml"
                               " 'context.train={pole_mass: [0.075, 0.2], cart_mass: [0.75, 2.0]}'"
                               " train.total_steps=600 train.warmup_steps=200 train.batch_size=64"
                               " train.eval_every=0 train.eval_episodes=2 --quiet";
  for (const std::string encoder : {"oracle", "dr"}) {
    INFO(encoder);
    const fs::path dir = temp_dir(encoder);
    const Result r =
        run("train" + cartpole + " encoder.name=" + encoder + " --out '" + dir.string() + "'");
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(read(dir / "config.yaml"), Contains("name: " + encoder));
  }
  const Result kl =
      run("train" + cartpole + " encoder.name=kl --out '" + temp_dir("kl").string() + "'");
  CHECK(kl.exit_code == 1);
  CHECK_THAT(kl.output,
             Contains("encoder 'kl' reads observation windows") && Contains("dr and oracle"));
}
