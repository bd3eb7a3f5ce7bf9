// Learning checks: the agents must really learn. Each trains with `bcpo train` and reads the
// final evaluation (mean over its episodes) from summary.json. Tagged [slow]: minutes each, run
// by `ctest -L slow`, not in CI's unit run.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace {

// Trains `config` (a file of configs/, or "" for the embedded default) and returns its
// summary.json.
std::string train_summary(const std::string& config, const std::string& overrides,
                          const std::string& tag) {
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_learning_" + std::to_string(::getpid())) / tag;
  fs::remove_all(dir);
  const std::string file = config.empty() ? "" : "'" BCPO_SOURCE_DIR "/configs/" + config + "' ";
  const std::string command =
      "'" BCPO_EXE "' train " + file + overrides + " --quiet --out '" + dir.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  std::ifstream in(dir / "summary.json");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

double summary_number(const std::string& summary, const std::string& key) {
  const auto at = summary.find("\"" + key + "\": ");
  REQUIRE(at != std::string::npos);
  return std::stod(summary.substr(at + key.size() + 4));
}

double final_eval_return(const std::string& config, const std::string& overrides,
                         const std::string& tag) {
  const std::string s = train_summary(config, overrides, tag);
  const double value = summary_number(s, "final_eval_return");
  UNSCOPED_INFO(config << " " << overrides << ": final evaluation return " << value << " (wall "
                       << summary_number(s, "wall_seconds") << " s)");
  return value;
}

}  // namespace

TEST_CASE("SAC learns the pendulum: >= -250 within 20000 steps, 3 seeds", "[slow]") {
  for (int seed = 0; seed < 3; ++seed) {
    CHECK(final_eval_return("pendulum_sac.yaml", "seed=" + std::to_string(seed),
                            "sac_pendulum_" + std::to_string(seed)) >= -250.0);
  }
}

TEST_CASE("TD3 learns the pendulum: >= -250 within 20000 steps, 3 seeds", "[slow]") {
  for (int seed = 0; seed < 3; ++seed) {
    CHECK(final_eval_return("pendulum_td3.yaml", "seed=" + std::to_string(seed),
                            "td3_pendulum_" + std::to_string(seed)) >= -250.0);
  }
}

TEST_CASE(
    "the main job (BCPO on CartPole, the embedded default) holds on seeds other than 0: "
    "in-distribution and OOD returns >= 475",
    "[slow]") {
  // Seed 4 fell short with constant learning rates, seed 6 with gamma 0.995 (docs/results.md,
  // "The main job, over seeds"): each caught an earlier default.
  for (int seed : {4, 6}) {
    const std::string s =
        train_summary("", "seed=" + std::to_string(seed), "main_" + std::to_string(seed));
    const double in_dist = summary_number(s, "in_dist_return");
    const double ood = summary_number(s, "ood_return");
    UNSCOPED_INFO("seed " << seed << ": in-distribution " << in_dist << ", OOD " << ood << " (wall "
                          << summary_number(s, "wall_seconds") << " s)");
    CHECK(in_dist >= 475.0);
    CHECK(ood >= 475.0);
  }
}

TEST_CASE("SAC learns the native CartPole: >= 475 within 30000 steps", "[slow]") {
  CHECK(final_eval_return("cartpole_sac.yaml", "", "sac_cartpole") >= 475.0);
}

TEST_CASE("SAC learns MuJoCo Hopper at kappa = 1: >= 1000 within 100000 steps", "[slow]") {
  CHECK(final_eval_return("hopper_sac.yaml", "", "sac_hopper") >= 1000.0);
}

TEST_CASE("SAC learns Bullet CartPole: >= 475 within 30000 steps", "[slow]") {
  CHECK(final_eval_return("cartpole_sac_bullet.yaml", "", "sac_cartpole_bullet") >= 475.0);
}

TEST_CASE("SAC learns Bullet Hopper at kappa = 1: >= 1000 within 150000 steps", "[slow]") {
  CHECK(final_eval_return("hopper_sac_bullet.yaml", "", "sac_hopper_bullet") >= 1000.0);
}

TEST_CASE("SAC learns Box2D CartPole: >= 475 within 30000 steps", "[slow]") {
  CHECK(final_eval_return("cartpole_sac_box2d.yaml", "", "sac_cartpole_box2d") >= 475.0);
}

TEST_CASE("SAC learns Box2D Hopper at kappa = 1: >= 1000 within 150000 steps", "[slow]") {
  CHECK(final_eval_return("hopper_sac_box2d.yaml", "", "sac_hopper_box2d") >= 1000.0);
}
