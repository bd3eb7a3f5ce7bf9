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

double final_eval_return(const std::string& config, const std::string& overrides,
                         const std::string& tag) {
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_learning_" + std::to_string(::getpid())) / tag;
  fs::remove_all(dir);
  const std::string command = "'" BCPO_EXE "' train '" BCPO_SOURCE_DIR "/configs/" + config + "' " +
                              overrides + " --quiet --out '" + dir.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  std::ifstream in(dir / "summary.json");
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  const auto at = s.find("\"final_eval_return\": ");
  REQUIRE(at != std::string::npos);
  const double value = std::stod(s.substr(at + 21));
  UNSCOPED_INFO(config << " " << overrides << ": final evaluation return " << value << " (wall "
                       << s.substr(s.find("\"wall_seconds\": ") + 16, 8) << " s)");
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
