// Evaluation over context grids: the grids, evaluate_grid on a real env and agent, and the
// `bcpo eval` / `bcpo embed` commands on a model folder written with save_run_model, and the
// diagnostics of z (embedding_stats, a pinned latent).
#include <catch2/catch.hpp>

#include "csv.hpp"
#include "run_command.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/embedding_stats.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/run_folder.hpp"
#include "bcpo/run_model.hpp"
#include "bcpo/train_options.hpp"
#include "bcpo/window_plan.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

bcpo::ContextFeature scaled(const std::string& name, double d) {
  return {name,
          "",
          "",
          d,
          {0.05 * d, 10 * d},
          {0.75 * d, 2.0 * d},
          {0.5 * d, 2.5 * d},
          {0.1 * d, 5.0 * d}};
}

bcpo::ContextSpace kappa_space() {
  return bcpo::ContextSpace({scaled("kappa", 1.0)});
}

bcpo::ContextSpace cartpole_space() {
  return bcpo::ContextSpace(
      {scaled("pole_mass", 0.1), scaled("pole_length", 0.5), scaled("cart_mass", 1.0)});
}

std::vector<double> values_of(const std::vector<bcpo::GridPoint>& grid, std::size_t feature) {
  std::vector<double> out;
  for (const auto& p : grid)
    out.push_back(p.context.values[feature]);
  return out;
}

std::string grid_error(const bcpo::ContextSpace& space, const std::string& grid) {
  try {
    bcpo::make_context_grid(space, grid);
  } catch (const bcpo::Error& e) {
    return e.what();
  }
  return "(no error)";
}

using Result = bcpo::test::CommandResult;

Result run_cli(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

std::string read(const fs::path& p) {
  return bcpo::test::read_file(p);
}

std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  return bcpo::test::read_csv_rows(p);
}

fs::path temp_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_eval_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A small native-cartpole run config (the 3-D context of configs/base/cartpole.yaml) with the
// given encoder (none when empty).
bcpo::ConfigNode small_config(const std::string& encoder,
                              const std::vector<std::string>& extra = {}) {
  std::vector<std::string> overrides = {"env.max_steps=60", "agent.name=sac",
                                        "agent.actor_hidden=[16,16]",
                                        "agent.critic_hidden=[16,16]"};
  if (!encoder.empty())
    overrides.push_back("encoder.name=" + encoder);
  if (encoder == "kl") {
    overrides.push_back("encoder.hidden=[16]");
    overrides.push_back("encoder.window=5");
  }
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  return bcpo::load_run_config(fs::path(BCPO_SOURCE_DIR "/configs/cartpole_native.yaml"),
                               overrides);
}

struct Built {
  bcpo::ConfigNode config;
  std::unique_ptr<bcpo::Registry> registry;
  bcpo::RunComponents run;
};

Built build(const std::string& encoder, const std::vector<std::string>& extra = {}) {
  Built b;
  b.config = small_config(encoder, extra);
  b.registry = std::make_unique<bcpo::Registry>(
      bcpo::Registry::default_search_path(bcpo::config_plugin_path(b.config)));
  b.run = bcpo::resolve_run(b.config, *b.registry);
  return b;
}

// A run folder holding a freshly initialised model, as `bcpo train` leaves it.
fs::path model_dir(const std::string& name, const std::string& encoder,
                   const std::vector<std::string>& overrides = {}) {
  const fs::path dir = temp_dir(name);
  Built b = build(encoder, overrides);
  bcpo::save_run_model(dir, b.config, *b.run.agent, b.run.encoder.get());
  return dir;
}

}  // namespace

TEST_CASE("a one-feature grid is the list of its values, in_train from the train range") {
  const bcpo::ContextSpace space = kappa_space();
  const auto ood = bcpo::make_context_grid(space, "ood");
  REQUIRE(ood.size() == 9);
  for (std::size_t i = 0; i < ood.size(); ++i) {
    CHECK(ood[i].context.values[0] == Approx(0.5 + 0.25 * static_cast<double>(i)));
    const double v = ood[i].context.values[0];
    CHECK(ood[i].in_train == (v >= 0.75 && v <= 2.0));
  }
  CHECK_FALSE(ood[0].in_train);  // 0.5
  CHECK(ood[1].in_train);        // 0.75: the train bound itself is in
  CHECK(ood[6].in_train);        // 2.0
  CHECK_FALSE(ood[7].in_train);  // 2.25
  CHECK_FALSE(ood[8].in_train);  // 2.5

  const auto in = bcpo::make_context_grid(space, "in");
  REQUIRE(in.size() == 9);
  CHECK(in.front().context.values[0] == Approx(0.75));
  CHECK(in.back().context.values[0] == Approx(2.0));
  CHECK(std::all_of(in.begin(), in.end(), [](const auto& p) { return p.in_train; }));

  const auto extreme = bcpo::make_context_grid(space, "extreme");
  REQUIRE(extreme.size() == 9);
  CHECK(extreme.front().context.values[0] == Approx(0.1));
  CHECK(extreme.back().context.values[0] == Approx(5.0));
}

TEST_CASE("A:B:STEP grids are scale factors of each default, B included when on the grid") {
  const bcpo::ContextSpace space = kappa_space();
  CHECK_THAT(values_of(bcpo::make_context_grid(space, "0.5:1.5:0.5"), 0),
             Catch::Matchers::Approx(std::vector<double>{0.5, 1.0, 1.5}));
  CHECK_THAT(values_of(bcpo::make_context_grid(space, "0.5:1.7:0.5"), 0),
             Catch::Matchers::Approx(std::vector<double>{0.5, 1.0, 1.5}));
  // 0.1 steps accumulate rounding; 2.0 is still reached.
  CHECK(bcpo::make_context_grid(space, "1:2:0.1").size() == 11);
  CHECK(bcpo::make_context_grid(space, "1.5:1.5:1").size() == 1);

  const bcpo::ContextSpace cp = cartpole_space();
  const auto grid = bcpo::make_context_grid(cp, "0.5:1.5:0.5");
  // Three axes of three values, the default (scale 1) listed once.
  REQUIRE(grid.size() == 7);
  CHECK(grid[0].context.values == std::vector<double>{0.05, 0.5, 1.0});
  CHECK(grid[1].context == cp.defaults());
  CHECK(grid[2].context.values == std::vector<double>{0.15000000000000002, 0.5, 1.0});
  CHECK(grid[3].context.values == std::vector<double>{0.1, 0.25, 1.0});
  CHECK(grid[6].context.values == std::vector<double>{0.1, 0.5, 1.5});
}

TEST_CASE("a several-feature grid varies one axis at a time and lists the default once") {
  const bcpo::ContextSpace space = cartpole_space();
  const bcpo::Context defaults = space.defaults();
  const auto grid = bcpo::make_context_grid(space, "ood");
  REQUIRE(grid.size() == 3 * 9 - 2);
  CHECK(std::count_if(grid.begin(), grid.end(),
                      [&](const auto& p) { return p.context == defaults; }) == 1);
  for (const auto& p : grid) {
    int changed = 0;
    bool in = true;
    for (std::size_t f = 0; f < space.size(); ++f) {
      changed += p.context.values[f] != defaults.values[f];
      in = in && space[f].train.contains(p.context.values[f]);
    }
    CHECK(changed <= 1);
    CHECK(p.in_train == in);
  }
  // Each axis spans its OOD range: 0.05..0.25 for the pole mass, in order.
  CHECK(grid[0].context.values[0] == Approx(0.05));
  CHECK(grid[8].context.values[0] == Approx(0.25));
  CHECK(std::count_if(grid.begin(), grid.end(), [](const auto& p) { return p.in_train; }) ==
        3 * 6 - 2);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    for (std::size_t j = i + 1; j < grid.size(); ++j)
      CHECK_FALSE(grid[i].context == grid[j].context);
  }
}

TEST_CASE("malformed grids are errors naming the grid and the problem") {
  const bcpo::ContextSpace space = kappa_space();
  CHECK_THAT(grid_error(space, "2:1:0.5"), Contains("'2:1:0.5'") && Contains("greater than"));
  CHECK_THAT(grid_error(space, "0.5:2:0"), Contains("'0.5:2:0'") && Contains("step must be > 0"));
  CHECK_THAT(grid_error(space, "0.5:2:-0.5"), Contains("step must be > 0"));
  CHECK_THAT(grid_error(space, "oops"),
             Contains("'oops'") && Contains("unknown grid") && Contains("ood"));
  CHECK_THAT(grid_error(space, "1:2"), Contains("unknown grid"));
  CHECK_THAT(grid_error(space, "1:2:0.5:1"), Contains("unknown grid"));
  CHECK_THAT(grid_error(space, "a:2:0.5"), Contains("'a'") && Contains("not a finite number"));
  CHECK_THAT(grid_error(space, "1::0.5"), Contains("empty"));
  CHECK_THAT(grid_error(space, "1:nan:0.5"), Contains("not a finite number"));
  // kappa's valid range is [0.05, 10].
  CHECK_THAT(grid_error(space, "0.01:1:0.5"),
             Contains("kappa") && Contains("0.01") && Contains("outside its valid range"));
  CHECK_THAT(grid_error(cartpole_space(), "1:20:1"),
             Contains("pole_mass") && Contains("1.1") && Contains("[0.005, 1]"));
}

TEST_CASE("evaluate_grid: a result per point, one return per episode, reproducible from the seed") {
  Built b = build("oracle");
  const auto grid = bcpo::make_context_grid(b.run.context_space, "0.5:1:0.25");
  REQUIRE(grid.size() == 7);
  auto eval = [&](std::uint64_t seed) {
    return bcpo::evaluate_grid(*b.run.eval_env, *b.run.agent, b.run.encoder.get(),
                               b.run.context_space, grid, 3, seed);
  };
  const bcpo::GridSummary a = eval(4), again = eval(4), other = eval(5);
  REQUIRE(a.points.size() == grid.size());
  bool differs = false;
  double in_sum = 0, ood_sum = 0;
  int in_count = 0, ood_count = 0;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    CHECK(a.points[i].point.context == grid[i].context);
    CHECK(a.points[i].returns.size() == 3);
    CHECK(a.points[i].returns == again.points[i].returns);
    differs = differs || a.points[i].returns != other.points[i].returns;
    for (double r : a.points[i].returns)
      CHECK((r > 0 && r <= 60));  // +1 per step, at most max_steps
    (grid[i].in_train ? in_sum : ood_sum) += a.points[i].mean();
    (grid[i].in_train ? in_count : ood_count) += 1;
  }
  CHECK(differs);
  REQUIRE(in_count > 0);
  REQUIRE(ood_count > 0);
  CHECK(a.in_dist_return == Approx(in_sum / in_count));
  CHECK(a.ood_return == Approx(ood_sum / ood_count));

  // Only in-distribution points: no OOD return.
  const auto in = bcpo::make_context_grid(b.run.context_space, "in");
  const auto s = bcpo::evaluate_grid(*b.run.eval_env, *b.run.agent, b.run.encoder.get(),
                                     b.run.context_space, in, 1, 0);
  CHECK(std::isnan(s.ood_return));
  CHECK(std::isfinite(s.in_dist_return));
}

TEST_CASE("evaluate_grid with a window encoder (kl) and without one (dr)") {
  for (const std::string encoder : {"kl", "dr"}) {
    INFO(encoder);
    Built b = build(encoder);
    const auto grid = bcpo::make_context_grid(b.run.context_space, "1:1.5:0.5");
    const auto a = bcpo::evaluate_grid(*b.run.eval_env, *b.run.agent, b.run.encoder.get(),
                                       b.run.context_space, grid, 2, 1);
    const auto c = bcpo::evaluate_grid(*b.run.eval_env, *b.run.agent, b.run.encoder.get(),
                                       b.run.context_space, grid, 2, 1);
    REQUIRE(a.points.size() == 4);
    for (std::size_t i = 0; i < a.points.size(); ++i)
      CHECK(a.points[i].returns == c.points[i].returns);
  }
}

TEST_CASE("mean and population std of a grid result") {
  bcpo::GridResult r;
  CHECK(std::isnan(r.mean()));
  r.returns = {1.0, 3.0};
  CHECK(r.mean() == Approx(2.0));
  CHECK(r.stddev() == Approx(1.0));
}

TEST_CASE("bcpo eval writes eval.csv and prints the table and the returns") {
  const fs::path dir = model_dir("eval", "oracle");
  const Result r = run_cli("eval '" + dir.string() + "' --grid ood --episodes 2");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("pole_mass") && Contains("cart_mass") && Contains("ood") &&
                           Contains("\u00b1"));
  CHECK_THAT(r.output, Contains("in_dist_return: ") && Contains("ood_return: "));
  CHECK_THAT(r.output, !Contains("n/a"));
  const auto rows = read_csv(dir / "eval.csv");
  REQUIRE(rows.size() == 1 + 25);
  // Feature columns named as the features (as scripts/bcpo_plot.py reads them).
  CHECK(rows[0] == std::vector<std::string>{"backend", "pole_mass", "pole_length", "cart_mass",
                                            "in_train", "return_mean", "return_std", "episodes"});
  int in = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    REQUIRE(rows[i].size() == 8);
    CHECK(rows[i][0] == "native");
    CHECK(rows[i][7] == "2");
    in += rows[i][4] == "1";
  }
  CHECK(in == 3 * 6 - 2);
  CHECK(rows[1][1] == "0.05");  // the first pole mass of the OOD range
  CHECK(rows[1][2] == "0.5");

  // The same seed prints the same numbers; the grid only from the in range: no OOD return.
  const std::string first = read(dir / "eval.csv");
  REQUIRE(run_cli("eval '" + dir.string() + "' --grid ood --episodes 2").exit_code == 0);
  CHECK(read(dir / "eval.csv") == first);
  const Result in_only = run_cli("eval '" + dir.string() + "' --grid in --episodes 1");
  REQUIRE(in_only.exit_code == 0);
  CHECK_THAT(in_only.output, Contains("ood_return: n/a"));
  CHECK_THAT(in_only.output, !Contains("in_dist_return: n/a"));
  // Another grid than the run's own (train.eval_grid, ood) has a file of its own: eval.csv,
  // what the training wrote, stays.
  CHECK(read(dir / "eval.csv") == first);
  CHECK(read_csv(dir / "eval_in.csv").size() == 1 + 27);
  REQUIRE(run_cli("eval '" + dir.string() + "' --grid 0.75:1:0.25 --episodes 1").exit_code == 0);
  CHECK(fs::exists(dir / "eval_0.75-1-0.25.csv"));
  CHECK(read(dir / "eval.csv") == first);
}

TEST_CASE("bcpo eval refuses a folder without a model, a bad grid and bad counts") {
  const fs::path empty = temp_dir("empty");
  Result r = run_cli("eval '" + empty.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("config.yaml") && Contains("missing"));

  const fs::path dir = model_dir("no_agent_state", "oracle");
  fs::remove(dir / "model" / "agent.state");
  r = run_cli("eval '" + dir.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("agent.state") && Contains("missing"));
  // A link to a device is refused before a byte is read (/dev/zero would be read until memory
  // runs out), and so is a folder.
  fs::create_symlink("/dev/zero", dir / "model" / "agent.state");
  r = run_cli("eval '" + dir.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("agent.state: cannot read: not a regular file"));
  fs::remove(dir / "model" / "agent.state");
  fs::create_directory(dir / "model" / "agent.state");
  r = run_cli("eval '" + dir.string() + "'");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("agent.state: cannot read: a folder"));

  const fs::path ok = model_dir("bad_args", "oracle");
  r = run_cli("eval '" + ok.string() + "' --grid 2:1:0.5");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("2:1:0.5"));
  r = run_cli("eval '" + ok.string() + "' --grid 0:1:0.5");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("pole_mass") && Contains("outside its valid range"));
  r = run_cli("eval '" + ok.string() + "' --episodes 0");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("--episodes"));
  CHECK_FALSE(fs::exists(ok / "eval.csv"));
}

TEST_CASE("bcpo embed writes a row of z per grid point and episode") {
  const fs::path dir = model_dir("embed_oracle", "oracle");
  const Result r = run_cli("embed '" + dir.string() + "' --grid 0.75:1.25:0.25 --episodes 3");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto rows = read_csv(dir / "embedding.csv");
  REQUIRE(rows.size() == 1 + 7 * 3);
  CHECK(rows[0] == std::vector<std::string>{"context_pole_mass", "context_pole_length",
                                            "context_cart_mass", "in_train", "episode", "z0", "z1",
                                            "z2"});
  for (std::size_t i = 1; i < rows.size(); ++i)
    REQUIRE(rows[i].size() == 8);
  CHECK(rows[1][4] == "0");
  CHECK(rows[3][4] == "2");
  // The oracle's z is the context normalized over the train range [0.75, 2] x default: the
  // default (scale 1) maps to -0.6, scale 0.75 to -1.
  CHECK(std::stod(rows[1][5]) == Approx(-1.0));  // pole_mass 0.075
  CHECK(std::stod(rows[1][6]) == Approx(-0.6));  // default pole_length
  CHECK(std::stod(rows[4][5]) == Approx(-0.6));  // the default context

  // An output it cannot replace fails the command before the other is touched.
  const std::string embedding = read(dir / "embedding.csv");
  fs::remove(dir / "embedding_summary.json");
  fs::create_directory(dir / "embedding_summary.json");
  const Result blocked = run_cli("embed '" + dir.string() + "' --episodes 1");
  CHECK(blocked.exit_code == 1);
  CHECK_THAT(blocked.output, Contains("embedding_summary.json: cannot replace it: a folder") &&
                                 !Contains("embedding_csv:"));
  CHECK(read(dir / "embedding.csv") == embedding);
}

TEST_CASE("bcpo eval with a damaged eval_summary.json leaves eval.csv as it was") {
  const fs::path dir = model_dir("eval_damaged_summary", "oracle");
  REQUIRE(run_cli("eval '" + dir.string() + "' --episodes 1").exit_code == 0);
  const std::string csv = read(dir / "eval.csv");
  std::ofstream(dir / "eval_summary.json") << "{bad";
  const Result r = run_cli("eval '" + dir.string() + "' --episodes 1 --seed 5");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("eval_summary.json") && Contains("not an eval summary"));
  CHECK(read(dir / "eval.csv") == csv);
}

TEST_CASE("bcpo embed with a window encoder, refused for dr") {
  const fs::path kl = model_dir("embed_kl", "kl");
  const Result r = run_cli("embed '" + kl.string() + "' --episodes 2");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto rows = read_csv(kl / "embedding.csv");
  REQUIRE(rows.size() == 1 + 25 * 2);
  CHECK(rows[0].back() == "z1");  // kl's default latent_dim is 2
  for (std::size_t i = 1; i < rows.size(); ++i) {
    REQUIRE(rows[i].size() == 3 + 2 + 2);
    CHECK(std::isfinite(std::stod(rows[i][5])));
  }

  const fs::path dr = model_dir("embed_dr", "dr");
  const Result refused = run_cli("embed '" + dr.string() + "'");
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.output,
             Contains("encoder 'dr' has no latent (latent_dim 0): nothing to embed"));
  CHECK_FALSE(fs::exists(dr / "embedding.csv"));
}

TEST_CASE("bcpo embed --actions sampled: training-like episodes, files of their own") {
  const fs::path kl = model_dir("embed_sampled", "kl");
  REQUIRE(run_cli("embed '" + kl.string() + "' --episodes 2").exit_code == 0);
  const Result r = run_cli("embed '" + kl.string() + "' --episodes 2 --actions sampled");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto mean_rows = read_csv(kl / "embedding.csv");
  const auto sampled_rows = read_csv(kl / "embedding_sampled.csv");
  REQUIRE(sampled_rows.size() == mean_rows.size());
  // Sampled actions make other windows, so other z; the same call again gives the same ones.
  CHECK(sampled_rows != mean_rows);
  CHECK_THAT(read(kl / "embedding_sampled_summary.json"), Contains("+sampled"));
  REQUIRE(run_cli("embed '" + kl.string() + "' --episodes 2 --actions sampled").exit_code == 0);
  CHECK(read_csv(kl / "embedding_sampled.csv") == sampled_rows);

  const Result bad = run_cli("embed '" + kl.string() + "' --actions noisy");
  CHECK(bad.exit_code != 0);
  CHECK_THAT(bad.output, Contains("--actions") && Contains("noisy"));
}

TEST_CASE("write_eval_csv: the backend, a column per feature, values to 6 significant digits") {
  const bcpo::ContextSpace space = cartpole_space();
  bcpo::GridSummary summary;
  bcpo::GridResult r;
  r.point.context.values = {0.090625, 1.0 / 3.0, 1.0};
  r.point.in_train = true;
  r.returns = {10.0, 12.5};
  summary.points.push_back(r);
  const fs::path file = temp_dir("csv") / "eval.csv";
  bcpo::write_eval_csv(file, space, summary, "native");
  CHECK(read(file) ==
        "backend,pole_mass,pole_length,cart_mass,in_train,return_mean,return_std,episodes\n"
        "native,0.090625,0.333333,1,1,11.25,1.25,2\n");
  for (const auto& entry : fs::directory_iterator(file.parent_path()))  // no temporary left
    CHECK(entry.path().filename().string().rfind(file.filename().string() + ".tmp", 0) != 0);
}

bool built(const std::string& plugin) {
  return fs::exists(fs::path(BCPO_TEST_PLUGIN_DIR) / ("bcpo_" + plugin + ".so"));
}

TEST_CASE("bcpo eval --backend evaluates on another engine, side by side with the own") {
  if (!built("mujoco")) {
    WARN("the mujoco backend is not built");
    return;
  }
  const fs::path dir = model_dir("eval_backend", "oracle");
  REQUIRE(run_cli("eval '" + dir.string() + "' --episodes 1").exit_code == 0);
  const Result r = run_cli("eval '" + dir.string() + "' --backend mujoco --episodes 1");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("backend mujoco (trained on native), grid ood: 25 points"));
  const auto rows = read_csv(dir / "eval_mujoco.csv");
  REQUIRE(rows.size() == 1 + 25);
  CHECK(rows[0][0] == "backend");
  for (std::size_t i = 1; i < rows.size(); ++i)
    CHECK(rows[i][0] == "mujoco");
  // The run's own evaluation is still there, and both sit in eval_summary.json.
  CHECK(read_csv(dir / "eval.csv")[1][0] == "native");
  const std::string summary = read(dir / "eval_summary.json");
  CHECK_THAT(summary, Contains("\"mujoco\": {\n    \"ood\": {\"in_dist_return\": ") &&
                          Contains("\"native\": {\n    \"ood\": {\"in_dist_return\": ") &&
                          Contains("\"points\": 25, \"episodes\": 1, \"seed\": 0"));
  // Another grid adds an entry, the others stay.
  REQUIRE(
      run_cli("eval '" + dir.string() + "' --backend mujoco --grid in --episodes 1").exit_code ==
      0);
  const std::string both = read(dir / "eval_summary.json");
  CHECK_THAT(both, Contains("\"in\": {") && Contains("\"ood\": {") && Contains("\"native\""));
}

TEST_CASE("bcpo eval --backend: unknown backends and tasks a backend lacks are clear errors") {
  const fs::path dir = model_dir("eval_backend_bad", "oracle");
  const Result unknown = run_cli("eval '" + dir.string() + "' --backend mujocoo --episodes 1");
  CHECK(unknown.exit_code == 1);
  CHECK_THAT(unknown.output, Contains("mujocoo") && Contains("native") && Contains("mixture"));
  CHECK_FALSE(fs::exists(dir / "eval_mujocoo.csv"));
  if (built("mujoco")) {
    CHECK_THAT(unknown.output, Contains("did you mean 'mujoco'"));
    // Pendulum is a native task only.
    const fs::path pendulum = temp_dir("eval_pendulum");
    bcpo::ConfigNode config = bcpo::load_run_config(
        fs::path(BCPO_SOURCE_DIR "/configs/pendulum_native.yaml"),
        {"agent.name=sac", "agent.actor_hidden=[16,16]", "agent.critic_hidden=[16,16]"});
    bcpo::Registry registry(bcpo::Registry::default_search_path());
    bcpo::RunComponents run = bcpo::resolve_run(config, registry);
    bcpo::save_run_model(pendulum, config, *run.agent, run.encoder.get());
    const Result lacks = run_cli("eval '" + pendulum.string() + "' --backend mujoco");
    CHECK(lacks.exit_code == 1);
    CHECK_THAT(lacks.output, Contains("--backend mujoco: cannot simulate this run's task "
                                      "'pendulum'"));
  }
}

TEST_CASE("bcpo eval --backend of a mixture run pins its engine feature") {
  if (!built("mujoco")) {
    WARN("the mujoco backend is not built");
    return;
  }
  const fs::path dir =
      model_dir("eval_mixture", "oracle", {"env.backend=mixture", "env.backends=[native, mujoco]"});
  const Result all = run_cli("eval '" + dir.string() + "' --episodes 1");
  INFO(all.output);
  REQUIRE(all.exit_code == 0);
  const auto rows = read_csv(dir / "eval.csv");
  REQUIRE(rows[0][4] == "engine");
  std::set<std::string> engines;
  for (std::size_t i = 1; i < rows.size(); ++i)
    engines.insert(rows[i][0]);
  CHECK(engines == std::set<std::string>{"native", "mujoco"});

  const Result pinned = run_cli("eval '" + dir.string() + "' --backend mujoco --episodes 1");
  INFO(pinned.output);
  REQUIRE(pinned.exit_code == 0);
  const auto mujoco = read_csv(dir / "eval_mujoco.csv");
  REQUIRE(mujoco.size() == 1 + 25);
  for (std::size_t i = 1; i < mujoco.size(); ++i) {
    CHECK(mujoco[i][0] == "mujoco");
    CHECK(mujoco[i][4] == "1");
  }
  const Result other = run_cli("eval '" + dir.string() + "' --backend bullet --episodes 1");
  CHECK(other.exit_code == 1);
  CHECK_THAT(other.output, Contains("trained on the mixture of native, mujoco; pick one"));
}

TEST_CASE("embedding_stats: a z that carries the context scores near 1, noise near 0") {
  // 9 contexts x 20 episodes; z0 = kappa + small noise, z1 pure noise.
  bcpo::Rng rng(3);
  const int points = 9, episodes = 20, n = points * episodes;
  Eigen::MatrixXd contexts(n, 1), informative(n, 2), noise(n, 2);
  std::vector<int> point_of_row;
  for (int p = 0; p < points; ++p) {
    for (int e = 0; e < episodes; ++e) {
      const int i = p * episodes + e;
      contexts(i, 0) = 0.5 + 0.25 * p;
      informative(i, 0) = contexts(i, 0) + 0.02 * rng.normal();
      informative(i, 1) = rng.normal();
      noise(i, 0) = rng.normal();
      noise(i, 1) = rng.normal();
      point_of_row.push_back(p);
    }
  }
  const auto good = bcpo::embedding_stats(contexts, informative, point_of_row, {"kappa"});
  REQUIRE(good.features.size() == 1);
  CHECK(good.rows == n);
  CHECK(good.points == points);
  CHECK(good.features[0].feature == "kappa");
  CHECK(good.features[0].probe_r2 > 0.99);
  // The noise dimension has the larger variance, so z's first component is mostly noise here:
  // the rank correlation says so, where the probe does not care.
  CHECK(good.features[0].pc1_rank_correlation < 0.5);
  // Within-point spread: z1's variance (~1) and z0's (~0.0004) of a total of ~1 + 0.42.
  CHECK(good.within_fraction() == Approx(1.0 / 1.42).margin(0.1));

  const auto bad = bcpo::embedding_stats(contexts, noise, point_of_row, {"kappa"});
  CHECK(bad.features[0].probe_r2 < 0.1);
  CHECK(bad.features[0].pc1_rank_correlation < 0.3);
  CHECK(bad.within_fraction() > 0.8);

  // Scaled up, the informative dimension becomes z's first component: ordered perfectly.
  Eigen::MatrixXd ordered = informative;
  ordered.col(0) *= 100;
  const auto main_axis = bcpo::embedding_stats(contexts, ordered, point_of_row, {"kappa"});
  CHECK(main_axis.features[0].pc1_rank_correlation > 0.95);
  CHECK(main_axis.within_fraction() < 0.05);

  // A constant feature cannot be probed; sizes must agree.
  const Eigen::MatrixXd constant = Eigen::MatrixXd::Ones(n, 1);
  CHECK(std::isnan(
      bcpo::embedding_stats(constant, informative, point_of_row, {"k"}).features[0].probe_r2));
  CHECK_THROWS_AS(bcpo::embedding_stats(contexts, informative.topRows(5), point_of_row, {"k"}),
                  bcpo::Error);
  CHECK_THROWS_AS(bcpo::embedding_stats(contexts, informative, point_of_row, {}), bcpo::Error);
  const std::string json = bcpo::embedding_stats_json(good, "ood");
  CHECK_THAT(json, Contains("\"grid\": \"ood\"") && Contains("\"kappa\": {\"probe_r2\": 0.99") &&
                       Contains("\"within_fraction\": "));
}

TEST_CASE("rank_correlation: Spearman's rho with average ranks for ties") {
  Eigen::VectorXd a(5), b(5), c(5), tied(4), other(4);
  a << 1, 2, 3, 4, 5;
  b << 10, 20, 30, 40, 1000;  // monotone: rho 1 although not linear
  c << 5, 4, 3, 2, 1;
  CHECK(bcpo::rank_correlation(a, b) == Approx(1.0));
  CHECK(bcpo::rank_correlation(a, c) == Approx(-1.0));
  tied << 1, 1, 2, 3;
  other << 1, 2, 3, 4;
  // Ranks 0.5, 0.5, 2, 3 against 0, 1, 2, 3.
  CHECK(bcpo::rank_correlation(tied, other) == Approx(0.9486833).epsilon(1e-6));
  CHECK(std::isnan(bcpo::rank_correlation(Eigen::VectorXd::Ones(4), other)));
  CHECK_THROWS_AS(bcpo::rank_correlation(a, other), bcpo::Error);
}

TEST_CASE("bcpo embed scores the oracle's z: linear in the context, no spread within a point") {
  const fs::path dir = model_dir("embed_stats", "oracle");
  const Result r = run_cli("embed '" + dir.string() + "' --grid 0.75:1.25:0.25 --episodes 3");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("pole_mass: probe_r2 1.000") &&
                           Contains("cart_mass: probe_r2 1.000") &&
                           Contains("within_fraction: 0.000"));
  const std::string json = read(dir / "embedding_summary.json");
  CHECK_THAT(json, Contains("\"rows\": 21") && Contains("\"points\": 7") &&
                       Contains("\"pole_length\": {\"probe_r2\": 1"));
}

TEST_CASE("a pinned latent replaces the inferred z for acting, not for latent()") {
  Built b = build("oracle");
  const auto& info = b.run.eval_env->info();
  bcpo::ContextualPolicy policy(b.run.agent.get(), b.run.encoder.get(), b.run.context_space,
                                static_cast<int>(info.observation_space.dim()),
                                static_cast<int>(info.action_space.dim()));
  const std::vector<float> wrong_size(2, 0.0f);
  CHECK_THROWS_AS(policy.pin_latent(wrong_size), bcpo::Error);

  const auto grid = bcpo::make_context_grid(b.run.context_space, "0.75:1.25:0.25");
  const bcpo::GridSummary inferred = bcpo::evaluate_grid(
      *b.run.eval_env, *b.run.agent, b.run.encoder.get(), b.run.context_space, grid, 2, 7);
  // The z of the default context (the oracle's: the context itself, normalized).
  const bcpo::Context default_context = b.run.context_space.defaults();
  const std::vector<float> z =
      bcpo::mean_latent_at(*b.run.eval_env, *b.run.agent, b.run.encoder.get(), b.run.context_space,
                           default_context, 2, 0);
  REQUIRE(z.size() == 3);
  CHECK(z[0] == Approx(-0.6));
  const bcpo::GridSummary pinned = bcpo::evaluate_grid(
      *b.run.eval_env, *b.run.agent, b.run.encoder.get(), b.run.context_space, grid, 2, 7, z);
  REQUIRE(pinned.points.size() == inferred.points.size());
  bool some_differ = false;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (grid[i].context == default_context)
      CHECK(pinned.points[i].returns == inferred.points[i].returns);  // the same z there
    else
      some_differ = some_differ || pinned.points[i].returns != inferred.points[i].returns;
  }
  CHECK(some_differ);
}

TEST_CASE("an agent's non-finite action is named as the agent's, not the env's") {
  struct NanAgent final : bcpo::Agent {
    void act(std::span<const float>, std::span<const float>, bool, bcpo::Rng&,
             std::span<float> action) override {
      std::fill(action.begin(), action.end(), 0.0f);
      action.back() = std::numeric_limits<float>::quiet_NaN();
    }
    bcpo::MetricsView update(const bcpo::TransitionBatch&, bcpo::Rng&) override { return {}; }
    std::int64_t update_count() const override { return 0; }
    void save(std::ostream&) const override {}
    void load(std::istream&) override {}
  } agent;
  Built b = build("oracle");
  const auto& info = b.run.eval_env->info();
  const auto obs_dim = static_cast<std::size_t>(info.observation_space.dim());
  const auto act_dim = static_cast<std::size_t>(info.action_space.dim());
  bcpo::ContextualPolicy policy(&agent, b.run.encoder.get(), b.run.context_space,
                                static_cast<int>(obs_dim), static_cast<int>(act_dim));
  policy.pin_latent(std::vector<float>(3, 0.0f));
  std::vector<float> observation(obs_dim, 0.0f), action(act_dim);
  bcpo::Rng rng(0);
  CHECK_THROWS_WITH(policy.act(observation, true, rng, action),
                    Catch::Contains("the agent plugin's act() wrote action[" +
                                    std::to_string(act_dim - 1) + "] = nan"));
}

TEST_CASE("bcpo eval --z-from evaluates with z pinned to another context's") {
  const fs::path dir = model_dir("eval_zfrom", "oracle");
  const Result r = run_cli("eval '" + dir.string() + "' --grid in --episodes 2 --z-from 1.5");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("z pinned to the mean z at pole_mass=0.15 pole_length=0.75 "
                                "cart_mass=1.5") &&
                           Contains("grid in+z_from=1.5"));
  CHECK(read_csv(dir / "eval_in_zfrom1.5.csv").size() == 1 + 27);
  CHECK_THAT(read(dir / "eval_summary.json"), Contains("\"in+z_from=1.5\": {"));
  CHECK_FALSE(fs::exists(dir / "eval.csv"));

  const Result invalid = run_cli("eval '" + dir.string() + "' --z-from 0");
  CHECK(invalid.exit_code == 1);
  CHECK_THAT(invalid.output, Contains("--z-from 0: ") && Contains("pole_mass"));
  const fs::path dr = model_dir("eval_zfrom_dr", "dr");
  const Result no_z = run_cli("eval '" + dr.string() + "' --z-from 1.5");
  CHECK(no_z.exit_code == 1);
  CHECK_THAT(no_z.output, Contains("no latent z") && Contains("no z to pin"));
}

TEST_CASE("encoder.window_start: z is the empty window's until then, then O_k's from that step") {
  Built b = build("kl", {"encoder.window_start=3"});
  REQUIRE(b.run.window.start == 3);
  const auto& info = b.run.eval_env->info();
  const int obs_dim = static_cast<int>(info.observation_space.dim());
  const int act_dim = static_cast<int>(info.action_space.dim());
  bcpo::ContextualPolicy policy(b.run.agent.get(), b.run.encoder.get(), b.run.context_space,
                                obs_dim, act_dim, b.run.window);
  bcpo::Rng rng(4);
  const bcpo::Context context = b.run.context_space.defaults();
  policy.begin(context, false, rng);
  const std::vector<float> empty_z(policy.latent().begin(), policy.latent().end());
  // Steps with distinct observations, so that any recorded step moves z.
  bcpo::WindowBatch expected;
  const int k = policy.window_length();
  expected.steps.setZero(k * (2 * obs_dim + act_dim), 1);
  expected.mask.setZero(k, 1);
  std::vector<float> obs(static_cast<std::size_t>(obs_dim)),
      action(static_cast<std::size_t>(act_dim));
  for (int t = 0; t < 3 + k + 2; ++t) {
    for (int i = 0; i < obs_dim; ++i)
      obs[static_cast<std::size_t>(i)] = 0.1f * static_cast<float>(t + i);
    action[0] = 0.5f - 0.1f * static_cast<float>(t);
    std::vector<float> next = obs;
    next[0] += 0.05f;
    policy.record(obs, action, next);
    const std::vector<float> z(policy.latent().begin(), policy.latent().end());
    if (t < 3) {
      CHECK(z == empty_z);
      CHECK_FALSE(policy.window_full());
    } else if (t < 3 + k) {
      CHECK(z != empty_z);
      const int slot = t - 3;
      float* out = expected.steps.data() + slot * (2 * obs_dim + act_dim);
      std::copy(obs.begin(), obs.end(), out);
      std::copy(action.begin(), action.end(), out + obs_dim);
      std::copy(next.begin(), next.end(), out + obs_dim + act_dim);
      expected.mask(slot, 0) = 1.0f;
    }
    CHECK(policy.window_full() == (t + 1 >= 3 + k));
  }
  // The final z is the encoder's mean of steps 3 .. 3 + k - 1.
  Eigen::MatrixXf contexts(static_cast<Eigen::Index>(b.run.context_space.size()), 1), mean, log_std;
  b.run.context_space.normalize_into(context, contexts.data());
  b.run.encoder->encode(expected, contexts, mean, log_std);
  for (int d = 0; d < policy.latent_dim(); ++d)
    CHECK(policy.latent()[static_cast<std::size_t>(d)] == mean(d, 0));
}

TEST_CASE("encoder.window_start past an episode's end is refused, naming the key") {
  try {
    build("kl", {"encoder.window_start=57"});  // 57 + 5 steps > env.max_steps = 60
    FAIL("no error");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("encoder.window_start") && Contains("60"));
  }
  CHECK(build("kl", {"encoder.window_start=55"}).run.window.start == 55);
  CHECK(build("dr").run.window.start == 0);
}

namespace {
// The actions a policy takes over one episode at `context` from reset seed `seed`.
std::vector<std::vector<float>> episode_actions(Built& b, bcpo::ContextualPolicy& policy,
                                                const bcpo::Context& context, std::uint64_t seed) {
  bcpo::Env& env = *b.run.eval_env;
  env.set_context(context);
  env.seed(seed);
  Eigen::VectorXf obs;
  env.reset(obs);
  bcpo::Rng rng(seed);
  policy.begin(context, false, rng);
  bcpo::StepResult result;
  std::vector<float> action(env.info().action_space.dim());
  std::vector<std::vector<float>> actions;
  while (true) {
    const std::span<const float> o(obs.data(), static_cast<std::size_t>(obs.size()));
    policy.act(o, true, rng, action);
    actions.push_back(action);
    env.step(action, result);
    policy.record(o, action,
                  {result.observation.data(), static_cast<std::size_t>(result.observation.size())});
    if (result.done())
      return actions;
    obs = result.observation;
  }
}
}  // namespace

TEST_CASE("train.window_actions: probe: O_k's steps play one sequence in every episode") {
  Built b = build("kl", {"encoder.window_start=2", "train.window_actions=probe"});
  REQUIRE(b.run.window.actions == bcpo::WindowActions::probe);
  const auto& info = b.run.eval_env->info();
  const int obs_dim = static_cast<int>(info.observation_space.dim());
  const int act_dim = static_cast<int>(info.action_space.dim());
  bcpo::ContextualPolicy probing(b.run.agent.get(), b.run.encoder.get(), b.run.context_space,
                                 obs_dim, act_dim, b.run.window);
  bcpo::WindowPlan plain_plan = b.run.window;
  plain_plan.actions = bcpo::WindowActions::policy;
  bcpo::ContextualPolicy plain(b.run.agent.get(), b.run.encoder.get(), b.run.context_space, obs_dim,
                               act_dim, plain_plan);
  const int k = probing.window_length();
  REQUIRE(k == 5);
  bcpo::Context light = b.run.context_space.defaults(), heavy = light;
  light.values[0] *= 0.5;
  heavy.values[0] *= 3.0;
  const auto a = episode_actions(b, probing, light, 11);
  const auto c = episode_actions(b, probing, heavy, 12);
  const auto agent_only = episode_actions(b, plain, light, 11);
  REQUIRE(a.size() > static_cast<std::size_t>(2 + k + 1));
  REQUIRE(c.size() > static_cast<std::size_t>(2 + k + 1));
  bcpo::ProbeActions expected(0, info.action_space);
  for (int t = 0; t < 2 + k; ++t) {
    INFO("step " << t);
    const auto& at = a[static_cast<std::size_t>(t)];
    if (t < 2) {  // before O_k the agent acts, as without the probe
      CHECK(at == agent_only[static_cast<std::size_t>(t)]);
      continue;
    }
    const std::span<const float> want = expected.at(t - 2);
    CHECK(std::equal(at.begin(), at.end(), want.begin(), want.end()));
    CHECK(c[static_cast<std::size_t>(t)] == at);  // another context, another reset: the same
    CHECK(info.action_space.contains(at));
  }
  // After O_k the agent acts again: its actions vary with the state, unlike the probe's.
  CHECK(a[static_cast<std::size_t>(2 + k)] != c[static_cast<std::size_t>(2 + k)]);
  // Another seed, another sequence; the same seed, the same one (it is not the run's seed).
  bcpo::ProbeActions other(1, info.action_space), again(0, info.action_space);
  const auto first = again.at(0), other_first = other.at(0);
  CHECK(std::vector<float>(first.begin(), first.end()) == a[2]);
  CHECK(std::vector<float>(other_first.begin(), other_first.end()) != a[2]);
}

TEST_CASE(
    "train.window_actions: probe without a window encoder, or with shifted training "
    "windows, is refused naming the key") {
  try {
    build("dr", {"train.window_actions=probe"});
    FAIL("no error");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("train.window_actions") && Contains("window length 0"));
  }
  try {
    Built b = build("kl", {"train.window_actions=probe", "train.encoder_window_shift=3"});
    bcpo::validate_run(b.config, b.run);
    FAIL("no error");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("encoder_window_shift") && Contains("window_actions: probe"));
  }
  try {
    build("kl", {"train.window_actions=probes"});
    FAIL("no error");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("window_actions") && Contains("probe"));
  }
  CHECK(build("kl").run.window.actions == bcpo::WindowActions::policy);
}

TEST_CASE(
    "bcpo train with train.window_actions: probe: every episode's window in the replay "
    "buffer is the probe's, warm-up included") {
  const fs::path dir = temp_dir("probe_train");
  const Result r = run_cli("train " BCPO_SOURCE_DIR
                           "/configs/cartpole_native.yaml env.max_steps=60 agent.name=sac "
                           "agent.actor_hidden=[16,16] agent.critic_hidden=[16,16] "
                           "encoder.name=kl encoder.hidden=[16] encoder.window=5 "
                           "train.window_actions=probe train.probe_seed=7 "
                           "train.total_steps=900 train.warmup_steps=300 train.batch_size=32 "
                           "train.encoder_batch_size=16 train.warmup_episodes=3 "
                           "train.encoder_pretrain_steps=3 train.encoder_updates=2 "
                           "train.eval_every=0 train.eval_episodes=1 train.eval_grid_episodes=1 "
                           "train.tensorboard=false --quiet --out '" +
                           dir.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(read(dir / "config.yaml"), Contains("window_actions: probe"));
  const bcpo::nn::ArchiveReader in = bcpo::nn::ArchiveReader::read_file(bcpo::checkpoint_path(dir));
  Built b = build("kl");
  const auto& bounds = b.run.eval_env->info().action_space;
  bcpo::ReplayBuffer buffer(static_cast<int>(b.run.eval_env->info().observation_space.dim()),
                            static_cast<int>(bounds.dim()), 500000);
  buffer.load(in, "replay");
  bcpo::ProbeActions probe(7, bounds);
  Eigen::MatrixXf obs(buffer.observation_dim(), 1), act(buffer.action_dim(), 1),
      next(buffer.observation_dim(), 1);
  std::size_t checked = 0, differing_after = 0;
  REQUIRE(buffer.episode_count() > 10);
  for (std::size_t e = 0; e < buffer.episode_count(); ++e) {
    const auto info = buffer.episode(e);
    for (int t = 0; t < std::min(info.length, 6); ++t) {
      buffer.fill_transition(info.id, t, obs, act, next, 0);
      const std::span<const float> want = probe.at(t);
      const bool same = std::equal(want.begin(), want.end(), act.data());
      if (t < 5) {
        INFO("episode " << info.id << " step " << t);
        CHECK(same);
        ++checked;
      } else {
        differing_after += same ? 0 : 1;
      }
    }
  }
  CHECK(checked > 50);
  CHECK(differing_after > 0);  // the agent (or the warm-up's random draws) acts after O_k
}

TEST_CASE(
    "train.probe_scale: the probe's actions within that share of the bounds, the same "
    "draws") {
  const bcpo::BoxSpace bounds{{-1.0f, 0.0f}, {1.0f, 4.0f}};
  bcpo::ProbeActions whole(3, bounds), narrow(3, bounds, 0.25);
  for (int t = 0; t < 50; ++t) {
    const auto w = whole.at(t), n = narrow.at(t);
    CHECK(std::abs(n[0]) <= 0.25f);
    CHECK(std::abs(n[1] - 2.0f) <= 0.5f);
    // The same uniform draw, mapped onto the narrower range.
    CHECK(n[0] == Approx(0.25 * w[0]).margin(1e-6));
    CHECK(n[1] - 2.0f == Approx(0.25 * (w[1] - 2.0f)).margin(1e-5));
  }
  CHECK_THROWS_WITH(bcpo::ProbeActions(3, bounds, 1.5), Contains("train.probe_scale"));
  Built b = build("kl", {"train.window_actions=probe", "train.probe_scale=0.3"});
  CHECK(b.run.window.probe_scale == Approx(0.3));
  try {
    build("kl", {"train.window_actions=probe", "train.probe_scale=2"});
    FAIL("no error");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("probe_scale"));
  }
}
