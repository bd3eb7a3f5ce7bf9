// `bcpo train` end to end on short runs: the run folder, determinism, and refusals.
#include <catch2/catch.hpp>

#include "csv.hpp"

#include "run_command.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using Result = bcpo::test::CommandResult;

Result run(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

std::string read(const fs::path& p) {
  return bcpo::test::read_file(p);
}

fs::path temp_dir(const std::string& name) {
  return bcpo::test::fresh_temp_dir("train", name);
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
  // train.final_policy's default: the last policy is the result.
  CHECK_THAT(summary,
             Contains("\"final_policy\": \"last\"") && Contains("\"final_policy_step\": 700"));
  // No encoder, no encoder time.
  CHECK_THAT(summary, Contains("\"encoder_update\": 0,") && Contains("\"phase_seconds\": {"));
}

namespace {

struct Evaluation {
  long long step;
  double mean_return;
};

std::vector<Evaluation> evaluations_of(const std::string& summary) {
  std::vector<Evaluation> out;
  const std::regex entry(R"re(\{"step": (\d+), "mean_return": ([-0-9.eE+]+)\})re");
  for (std::sregex_iterator it(summary.begin(), summary.end(), entry), end; it != end; ++it)
    out.push_back({std::stoll((*it)[1]), std::stod((*it)[2])});
  return out;
}

double summary_number(const std::string& summary, const std::string& key) {
  std::smatch m;
  REQUIRE(std::regex_search(summary, m, std::regex("\"" + key + "\": ([-0-9.eE+]+)")));
  return std::stod(m[1]);
}

std::string output_line(const std::string& output, const std::string& key) {
  const auto at = output.find(key + ": ");
  REQUIRE(at != std::string::npos);
  return output.substr(at, output.find('\n', at) - at);
}

}  // namespace

TEST_CASE("train.final_policy best gives the policy of the best evaluation, model and grid too") {
  // Early pendulum policies score unevenly from one evaluation to the next: over three seeds
  // some evaluation beats the last one (a pick to check), and the rule is checked on each.
  int picked_earlier = 0;
  for (int seed : {0, 1, 2}) {
    const fs::path dir = temp_dir("final_policy_" + std::to_string(seed));
    const Result r = run("train " BCPO_SOURCE_DIR
                         "/configs/pendulum_sac.yaml train.total_steps=700 train.warmup_steps=200"
                         " train.batch_size=64 train.eval_every=100 train.eval_episodes=2"
                         " train.final_policy=best seed=" +
                         std::to_string(seed) + " --out '" + dir.string() + "'");
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string summary = read(dir / "summary.json");
    const std::vector<Evaluation> evals = evaluations_of(summary);
    REQUIRE(evals.size() == 7);  // steps 100 ... 600 and the last policy's at 700
    std::size_t best = 0;
    for (std::size_t i = 1; i < evals.size(); ++i) {
      if (evals[i].mean_return >= evals[best].mean_return)
        best = i;  // the latest among equals
    }
    CHECK(summary_number(summary, "final_policy_step") == evals[best].step);
    // The kept policy evaluated again on the same contexts and resets: the same return, and
    // no warning that SAC's load() missed some state.
    CHECK(summary_number(summary, "final_eval_return") ==
          Approx(evals[best].mean_return).epsilon(1e-8));
    CHECK_THAT(summary, !Contains("does not restore everything"));
    CHECK(summary_number(summary, "last_policy_eval_return") ==
          Approx(evals.back().mean_return).epsilon(1e-8));
    if (best + 1 == evals.size())
      continue;
    ++picked_earlier;
    CHECK_THAT(r.output, Contains("final_policy_step: " + std::to_string(evals[best].step)));
    // model/ holds the kept policy: bcpo eval of the folder gives the training's grid figures.
    const Result again =
        run("eval '" + dir.string() + "' --episodes 3 --seed " + std::to_string(seed));
    INFO(again.output);
    REQUIRE(again.exit_code == 0);
    CHECK(output_line(again.output, "in_dist_return") == output_line(r.output, "in_dist_return"));
    CHECK(output_line(again.output, "ood_return") == output_line(r.output, "ood_return"));
  }
  CHECK(picked_earlier >= 1);
}

TEST_CASE("a linear learning-rate schedule ends at the run's planned updates") {
  // 700 steps, 200 of warm-up, one update per step: the agent is told of 500 planned updates,
  // and each update's factor is 1 - (1 - 0.2) * min(1, (updates before it) / 500).
  const fs::path dir = temp_dir("lr_schedule");
  const Result r = run("train" + kShort + " agent.lr_schedule=linear agent.lr_final=0.2 --out '" +
                       dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto rows = bcpo::test::read_csv_rows(dir / "metrics.csv");
  REQUIRE(rows.size() == 4);
  const auto column = [&](const std::string& name) {
    const auto it = std::find(rows[0].begin(), rows[0].end(), name);
    REQUIRE(it != rows[0].end());
    return static_cast<std::size_t>(it - rows[0].begin());
  };
  const std::size_t updates = column("updates"), scale = column("lr_scale");
  // The first episode ends in the warm-up: no update yet, an empty cell.
  CHECK(rows[1][scale].empty());
  for (std::size_t i = 2; i < rows.size(); ++i) {
    const double done = std::stod(rows[i][updates]) - 1;
    CHECK(std::stod(rows[i][scale]) == Approx(1 - 0.8 * std::min(1.0, done / 500)));
  }
  CHECK(std::stod(rows.back()[scale]) < 0.5);
  CHECK_THAT(read(dir / "config.yaml"),
             Contains("lr_schedule: linear") && Contains("lr_final: 0.2"));
}

TEST_CASE("the same seed gives the same run, another seed another") {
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

TEST_CASE("bcpo train refuses train and encoder keys that contradict each other") {
  const fs::path dir = temp_dir("contradict");
  const std::string config =
      "train " BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml --quiet --out '" + dir.string() + "' ";
  SECTION("a window that automatic growth would have to shrink") {
    const Result r =
        run(config + "'encoder={name: kl, auto_window: true, window: 20, max_window: 10}'");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("encoder.max_window") && Contains("below encoder.window = 20"));
    // Without growth max_window is not read: the same keys train.
    CHECK(run(config + "'encoder={name: kl, auto_window: false, window: 20, max_window: 10}' "
                       "train.total_steps=300 train.warmup_steps=200 train.batch_size=64 "
                       "train.eval_every=0 train.eval_episodes=1 train.eval_grid_episodes=0")
              .exit_code == 0);
  }
  SECTION("N_enc per T steps with N_enc = 0") {
    const Result r = run(config +
                         "'encoder={name: kl}' train.encoder_updates=0 "
                         "train.encoder_updates_per_steps=1000");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("train.encoder_updates_per_steps") &&
                             Contains("train.encoder_updates = 0"));
    CHECK_FALSE(fs::exists(dir / "metrics.csv"));
  }
  SECTION("update blocks without per-steps updates") {
    const Result r = run(config + "'encoder={name: kl}' train.encoder_update_blocks=true");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output,
               Contains("train.encoder_update_blocks") && Contains("encoder_updates_per_steps"));
    CHECK_FALSE(fs::exists(dir / "metrics.csv"));
  }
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

namespace {

// A small CSV reader: the header's column names and the rows' cells as text.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    REQUIRE(it != header.end());
    return static_cast<std::size_t>(it - header.begin());
  }
};

Csv read_csv(const fs::path& path) {
  Csv csv;
  auto rows = bcpo::test::read_csv_rows(path);
  if (!rows.empty()) {
    csv.header = rows.front();
    csv.rows.assign(rows.begin() + 1, rows.end());
  }
  return csv;
}

// A number after "key": in summary.json.
double json_value(const std::string& json, const std::string& key) {
  const std::string needle = "\"" + key + "\": ";
  const auto at = json.find(needle);
  REQUIRE(at != std::string::npos);
  return std::stod(json.substr(at + needle.size()));
}

// CartPole with two varied features and small networks: quick enough for a unit test.
const std::string kCartpole = " " BCPO_SOURCE_DIR
                              "/configs/cartpole_sac.yaml"
                              " 'context.train={pole_mass: [0.075, 0.2], cart_mass: [0.75, 2.0]}'"
                              " agent.actor_hidden=[32,32] agent.critic_hidden=[32,32] "
                              "train.total_steps=600 train.warmup_steps=200"
                              " train.batch_size=64 train.eval_every=0 train.eval_episodes=2"
                              " train.eval_grid_episodes=1 --quiet";
const std::string kSmallEncoderSchedule =
    " train.encoder_batch_size=32 train.encoder_pretrain_steps=20 train.encoder_updates=5";
const std::string kSmallEncoder = " encoder.hidden=[32,32]" + kSmallEncoderSchedule;

}  // namespace

TEST_CASE(
    "bcpo train runs every encoder: the dr and oracle baselines and the kl and infonce "
    "bottlenecks") {
  for (const std::string encoder : {"oracle", "dr", "kl", "infonce"}) {
    INFO(encoder);
    const bool window = encoder == "kl" || encoder == "infonce";
    const fs::path dir = temp_dir(encoder);
    const Result r = run("train" + kCartpole + " encoder.name=" + encoder +
                         (window ? kSmallEncoder : "") + " --out '" + dir.string() + "'");
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(read(dir / "config.yaml"), Contains("name: " + encoder));
    const std::string summary = read(dir / "summary.json");
    CHECK_THAT(summary, Contains("\"in_dist_return\": ") && Contains("\"ood_return\": "));
    CHECK(fs::exists(dir / "model" / "agent.state"));
    CHECK(fs::exists(dir / "model" / "config.yaml"));
    CHECK(fs::exists(dir / "eval.csv"));
    const Csv metrics = read_csv(dir / "metrics.csv");
    const bool has_ib_columns = std::find(metrics.header.begin(), metrics.header.end(),
                                          "mi_estimate") != metrics.header.end();
    CHECK(has_ib_columns == window);
    // Only trainable encoders are updated.
    CHECK((json_value(summary, "encoder_updates") > 0) == window);
    // The run's model evaluates as the trainer left it.
    const Result eval = run("eval '" + dir.string() + "' --grid in --episodes 1");
    INFO(eval.output);
    CHECK(eval.exit_code == 0);
    CHECK_THAT(eval.output, Contains("in_dist_return:"));
  }
}

TEST_CASE("a run gives the same bits on 1 and 2 threads: metrics, model and summary") {
  // BCPO (the kl encoder) with SAC, and TD3 with domain randomization.
  for (const std::string& method : {std::string(" encoder.name=kl") + kSmallEncoder,
                                    std::string(" agent.name=td3 encoder.name=dr")}) {
    INFO(method);
    std::vector<fs::path> dirs;
    for (const char* threads : {"1", "2"}) {
      dirs.push_back(temp_dir(std::string("threads") + threads));
      const Result r = run("train" + kCartpole + method + " train.threads=" + threads + " --out '" +
                           dirs.back().string() + "'");
      INFO(r.output);
      REQUIRE(r.exit_code == 0);
      CHECK_THAT(read(dirs.back() / "summary.json"),
                 Contains(std::string("\"threads\": ") + threads));
    }
    // Every column but the wall-clock one.
    const Csv one = read_csv(dirs[0] / "metrics.csv"), two = read_csv(dirs[1] / "metrics.csv");
    REQUIRE(one.header == two.header);
    REQUIRE(one.rows.size() == two.rows.size());
    const std::size_t clock = one.column("steps_per_second");
    for (std::size_t row = 0; row < one.rows.size(); ++row) {
      for (std::size_t col = 0; col < one.header.size(); ++col) {
        if (col != clock)
          REQUIRE(one.rows[row][col] == two.rows[row][col]);
      }
    }
    for (const char* file : {"model/agent.state", "model/encoder.state", "eval.csv"}) {
      INFO(file);
      if (fs::exists(dirs[0] / file))
        CHECK(read(dirs[0] / file) == read(dirs[1] / file));
    }
    const auto eval_returns = [](const fs::path& dir) {
      const std::string text = read(dir / "summary.json");
      return text.substr(text.find("\"final_eval_return\""), 200);
    };
    CHECK(eval_returns(dirs[0]) == eval_returns(dirs[1]));
  }
}

TEST_CASE("a context sampler that samples outside the train ranges is named, before an episode") {
  const fs::path dir = temp_dir("stray");
  const Result r = bcpo::test::run_command(
      "BCPO_PLUGIN_PATH='" BCPO_BROKEN_PLUGIN_DIR "/stray' '" BCPO_EXE "' train" + kCartpole +
      " context.sampler=stray --out '" + dir.string() + "'");
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("context sampler 'stray': sample() returned") &&
                           Contains("outside the train ranges"));
  CHECK_FALSE(fs::exists(dir / "metrics.csv"));

  // A plugin that takes a built-in's name is said to replace it.
  const Result shadowed = bcpo::test::run_command(
      "BCPO_PLUGIN_PATH='" BCPO_BROKEN_PLUGIN_DIR "/shadow' '" BCPO_EXE "' train" + kCartpole +
      " --quiet --out '" + temp_dir("shadowed").string() + "'");
  INFO(shadowed.output);
  CHECK(shadowed.exit_code == 0);
  CHECK_THAT(shadowed.output, Contains("warning: context sampler 'uniform' comes from ") &&
                                  Contains("bcpo_shadow_uniform.so; it shadows the one in ") &&
                                  Contains("bcpo_uniform.so"));
}

TEST_CASE(
    "a trainable encoder that reports no mutual-information estimate gets a warning, and "
    "auto_window an error") {
  const std::string plugins =
      "BCPO_PLUGIN_PATH='" BCPO_BROKEN_PLUGIN_DIR "/silent_encoder' '" BCPO_EXE "' train";
  const fs::path dir = temp_dir("silent");
  const Result r = bcpo::test::run_command(plugins + kCartpole + " encoder.name=silent" +
                                           kSmallEncoderSchedule + " --out '" + dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string summary = read(dir / "summary.json");
  CHECK_THAT(summary, Contains("\"mi_estimate\": null") &&
                          Contains("encoder 'silent' reports no I(C;Z) estimate"));
  // The summary records which library provided each plugin (BCPO_PLUGIN_PATH is not saved).
  CHECK_THAT(summary, Contains("\"encoder\": {\"name\": \"silent\", \"version\": ") &&
                          Contains("silent_encoder/bcpo_silent_encoder.so\"}") &&
                          Contains("\"agent\": {\"name\": \"sac\""));
  // Its typed loss is logged; the columns the trainer fills exist.
  const Csv metrics = read_csv(dir / "metrics.csv");
  const std::size_t loss = metrics.column("ib_loss"), mi = metrics.column("mi_estimate");
  REQUIRE(!metrics.rows.empty());
  CHECK(metrics.rows.back()[loss] == "0");
  CHECK(metrics.rows.back()[mi] == "nan");

  const Result grow = bcpo::test::run_command(
      plugins + kCartpole + " encoder.name=silent encoder.auto_window=true" +
      kSmallEncoderSchedule + " --out '" + temp_dir("silent_grow").string() + "'");
  INFO(grow.output);
  CHECK(grow.exit_code != 0);
  CHECK_THAT(grow.output, Contains("encoder 'silent'") && Contains("auto_window") &&
                              Contains("EncoderUpdate::mi_estimate"));
}

TEST_CASE("the BCPO schedule is what the config says: warm-up, P, N_enc, N_rl and beta") {
  const fs::path dir = temp_dir("schedule");
  std::string base = kCartpole;  // with 900 steps (an override is given once)
  base.replace(base.find("train.total_steps=600"), 21, "train.total_steps=900");
  const Result r = run("train" + base +
                       " encoder.name=kl encoder.hidden=[32,32]"
                       " train.encoder_batch_size=32 train.warmup_episodes=12"
                       " train.encoder_pretrain_steps=7 train.encoder_updates=3"
                       " train.updates_per_step=2"
                       " train.beta_start=0.01 train.beta_end=0.5 --out '" +
                       dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string summary = read(dir / "summary.json");
  const auto warmup_end = static_cast<std::int64_t>(json_value(summary, "warmup_end_step"));
  const Csv metrics = read_csv(dir / "metrics.csv");
  const std::size_t step_col = metrics.column("step"), episode_col = metrics.column("episode");
  const std::size_t beta_col = metrics.column("beta"), updates_col = metrics.column("updates");
  // Warm-up lasts 200 steps and 12 complete episodes (CartPole's random episodes are short, so
  // the episodes decide): it ends at the end of the 12th episode.
  std::int64_t twelfth_end = -1;
  for (const auto& row : metrics.rows) {
    if (row[episode_col] == "12")
      twelfth_end = std::stoll(row[step_col]);
  }
  CHECK(warmup_end >= 200);
  CHECK(warmup_end == std::max<std::int64_t>(200, twelfth_end));
  // N_rl = 2 agent updates per step from the end of the warm-up on.
  CHECK(json_value(summary, "updates") == 2 * (900 - warmup_end + 1));
  // P = 7 at the end of the warm-up, then N_enc = 3 after each episode that ended later.
  std::int64_t later_episodes = 0;
  for (const auto& row : metrics.rows) {
    const std::int64_t step = std::stoll(row[step_col]);
    if (step <= warmup_end) {
      CHECK(row[beta_col].empty());
      CHECK(row[updates_col] == "0");
      continue;
    }
    ++later_episodes;
    // beta is linear from beta_start at the end of the warm-up to beta_end at the last step.
    const double expected = 0.01 + (0.5 - 0.01) * static_cast<double>(step - warmup_end) /
                                       static_cast<double>(900 - warmup_end);
    CHECK(std::stod(row[beta_col]) == Approx(expected).epsilon(1e-4));
  }
  REQUIRE(later_episodes > 0);
  CHECK(json_value(summary, "encoder_updates") == 7 + 3 * later_episodes);

  // Where the time went: every part of the loop is timed, and the parts add up to the run.
  double phases = 0;
  for (const char* phase : {"collecting", "agent_update", "encoder_update", "evaluation",
                            "grid_evaluation", "saving"}) {
    const double seconds = json_value(summary, phase);
    CHECK(seconds >= 0);
    phases += seconds;
  }
  CHECK(json_value(summary, "agent_update") > 0);
  CHECK(json_value(summary, "encoder_update") > 0);
  const double wall = json_value(summary, "wall_seconds");
  CHECK(phases >= 0.9 * wall);
  CHECK(phases <= wall + 2.0);  // the final saves come after wall_seconds
  // The command prints the phases of 0.05 s or more: a short run on a quiet machine may have
  // none above it, so only the line itself is certain (summary.json holds them all, above).
  CHECK_THAT(r.output, Contains("phase_seconds: "));
}

TEST_CASE("train.encoder_updates_per_steps gives N_enc per T steps, by each episode's length") {
  const fs::path per_episode = temp_dir("per_episode"), per_steps = temp_dir("per_steps");
  std::string base = kCartpole;
  base.replace(base.find("train.total_steps=600"), 21, "train.total_steps=900");
  const std::string schedule =
      " encoder.name=kl encoder.hidden=[32,32]"
      " train.encoder_batch_size=32 train.warmup_episodes=12"
      " train.encoder_pretrain_steps=7 train.encoder_updates=4";
  const Result a = run("train" + base + schedule + " --out '" + per_episode.string() + "'");
  const Result b = run("train" + base + schedule + " train.encoder_updates_per_steps=50 --out '" +
                       per_steps.string() + "'");
  INFO(a.output << b.output);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  // After the warm-up, episodes ending later are learning episodes; their lengths decide.
  const auto later_episodes = [](const fs::path& dir, std::int64_t& steps) {
    const auto warmup_end =
        static_cast<std::int64_t>(json_value(read(dir / "summary.json"), "warmup_end_step"));
    const Csv metrics = read_csv(dir / "metrics.csv");
    std::int64_t episodes = 0;
    steps = 0;
    for (const auto& row : metrics.rows) {
      if (std::stoll(row[metrics.column("step")]) <= warmup_end)
        continue;
      ++episodes;
      steps += std::stoll(row[metrics.column("length")]);
    }
    return episodes;
  };
  std::int64_t steps_a = 0, steps_b = 0;
  const std::int64_t episodes_a = later_episodes(per_episode, steps_a);
  const std::int64_t episodes_b = later_episodes(per_steps, steps_b);
  REQUIRE(episodes_a > 0);
  REQUIRE(episodes_b > 0);
  // The default: N_enc = 4 after every episode. Per T = 50 steps: floor(4 x steps / 50) over
  // the run, whatever the episodes' lengths (CartPole's early episodes are short: fewer updates).
  CHECK(json_value(read(per_episode / "summary.json"), "encoder_updates") == 7 + 4 * episodes_a);
  CHECK(json_value(read(per_steps / "summary.json"), "encoder_updates") == 7 + (4 * steps_b) / 50);
  CHECK((4 * steps_b) / 50 != 4 * episodes_b);  // the two schedules differ on this run
}

TEST_CASE("train.snapshot_every keeps the model of each multiple for bcpo embed and eval") {
  const fs::path dir = temp_dir("snapshots");
  const Result r = run("train" + kCartpole + " encoder.name=kl" + kSmallEncoder +
                       " train.snapshot_every=200 --out '" + dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const fs::path snapshots = dir / "snapshots";
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(snapshots))
    names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"step_200", "step_400", "step_600"});
  for (const auto& name : names) {
    for (const char* file : {"config.yaml", "agent.state", "encoder.state"})
      CHECK(fs::is_regular_file(snapshots / name / file));
  }
  // The last step's snapshot is the last policy, which model/ holds here (no evaluation kept
  // another); an earlier one is another state.
  CHECK(read(snapshots / "step_600" / "agent.state") == read(dir / "model" / "agent.state"));
  CHECK(read(snapshots / "step_600" / "encoder.state") == read(dir / "model" / "encoder.state"));
  CHECK(read(snapshots / "step_200" / "encoder.state") != read(dir / "model" / "encoder.state"));

  // bcpo embed --snapshot writes beside the snapshot; the run's own files stay as they are.
  const std::string grid = " --grid 0.75:1.25:0.25 --episodes 2";
  const Result early = run("embed '" + dir.string() + "' --snapshot 200" + grid);
  INFO(early.output);
  REQUIRE(early.exit_code == 0);
  CHECK(fs::exists(snapshots / "step_200" / "embedding.csv"));
  CHECK(fs::exists(snapshots / "step_200" / "embedding_summary.json"));
  CHECK_FALSE(fs::exists(dir / "embedding.csv"));
  REQUIRE(run("embed '" + dir.string() + "'" + grid).exit_code == 0);
  REQUIRE(run("embed '" + dir.string() + "' --snapshot 600" + grid).exit_code == 0);
  CHECK(read(snapshots / "step_600" / "embedding.csv") == read(dir / "embedding.csv"));
  CHECK(read(snapshots / "step_200" / "embedding.csv") != read(dir / "embedding.csv"));
  const Result eval = run("eval '" + dir.string() + "' --snapshot 400 --episodes 1");
  INFO(eval.output);
  REQUIRE(eval.exit_code == 0);
  CHECK(fs::exists(snapshots / "step_400" / "eval.csv"));
  CHECK(fs::exists(snapshots / "step_400" / "eval_summary.json"));

  // A step without a snapshot names the ones there are; a run without any says why.
  const Result missing = run("eval '" + dir.string() + "' --snapshot 300");
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output,
             Contains("no snapshot of step 300") && Contains("the run has steps 200, 400, 600"));
  const fs::path plain = temp_dir("no_snapshots");
  REQUIRE(run("train" + kShort + " --out '" + plain.string() + "'").exit_code == 0);
  const Result none = run("embed '" + plain.string() + "' --snapshot 700");
  CHECK(none.exit_code == 1);
  CHECK_THAT(none.output, Contains("train.snapshot_every was 0"));
  CHECK_FALSE(fs::exists(plain / "snapshots"));

  // Overwriting a run clears its snapshots; a tiny interval is refused before the run starts.
  REQUIRE(run("train" + kCartpole + " encoder.name=kl" + kSmallEncoder +
              " train.snapshot_every=300 --overwrite --out '" + dir.string() + "'")
              .exit_code == 0);
  CHECK(fs::exists(snapshots / "step_300"));
  CHECK_FALSE(fs::exists(snapshots / "step_200"));
  const fs::path tiny_dir = temp_dir("tiny_interval");
  const Result tiny = run("train " BCPO_SOURCE_DIR
                          "/configs/hopper_sac.yaml "
                          "train.snapshot_every=50 --out '" +
                          tiny_dir.string() + "'");
  CHECK(tiny.exit_code == 1);
  CHECK_THAT(tiny.output, Contains("train.snapshot_every") && Contains("snapshots of the model") &&
                              Contains("at most 1000"));
  CHECK_FALSE(fs::exists(tiny_dir / "metrics.csv"));
}

TEST_CASE("bcpo train refuses a malformed evaluation grid before it starts") {
  const fs::path dir = temp_dir("grid");
  const Result r =
      run("train" + kCartpole + " train.eval_grid=2:1:0.5 --out '" + dir.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("eval_grid") && Contains("2:1:0.5"));
  CHECK_FALSE(fs::exists(dir / "metrics.csv"));
}
