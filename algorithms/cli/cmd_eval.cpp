// bcpo eval RUN_DIR [--grid in|ood|extreme|A:B:STEP] [--episodes N] [--seed S]: evaluate a
// trained run's model over a grid of contexts with the deterministic policy, write
// RUN_DIR/eval.csv and print a table and the in-distribution / OOD returns.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/run_model.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

std::string format_return(double x) {
  return std::isfinite(x) ? fmt::format("{:.2f}", x) : std::string("n/a");
}

void print_table(const ContextSpace& space, const GridSummary& summary) {
  std::vector<std::size_t> widths;
  std::string header;
  for (const ContextFeature& f : space.features()) {
    widths.push_back(std::max<std::size_t>(f.name.size(), 9));
    header += fmt::format("{:>{}}  ", f.name, widths.back());
  }
  // The returns column: "mean ± std", right-aligned on the "±".
  std::vector<std::string> means, stds;
  std::size_t mean_width = 6, std_width = 3;
  for (const GridResult& r : summary.points) {
    means.push_back(format_return(r.mean()));
    stds.push_back(format_return(r.stddev()));
    mean_width = std::max(mean_width, means.back().size());
    std_width = std::max(std_width, stds.back().size());
  }
  header += fmt::format("{:<4}  {:>{}}   {:>{}}", "set", "return", mean_width, "std", std_width);
  fmt::print("{}\n", header);
  for (std::size_t i = 0; i < summary.points.size(); ++i) {
    const GridResult& r = summary.points[i];
    std::string line;
    for (std::size_t f = 0; f < space.size(); ++f)
      line += fmt::format("{:>{}}  ", fmt::format("{:.6g}", r.point.context.values[f]), widths[f]);
    line += fmt::format("{:<4}  {:>{}} \u00b1 {:>{}}", r.point.in_train ? "in" : "ood", means[i],
                        mean_width, stds[i], std_width);
    fmt::print("{}\n", line);
  }
}

struct EvalOptions {
  std::string run_dir;
  std::string grid = "ood";
  int episodes = 10;
  std::uint64_t seed = 0;
};

int run_eval(const EvalOptions& o) {
  if (o.episodes < 1)
    throw Error(fmt::format("--episodes must be >= 1, got {}", o.episodes));
  const std::filesystem::path dir(o.run_dir);
  RunModel model = load_run_model(dir);
  const ContextSpace& space = model.run.context_space;
  const std::vector<GridPoint> grid = make_context_grid(space, o.grid);
  const GridSummary summary =
      evaluate_grid(*model.run.eval_env, *model.run.agent, model.run.encoder.get(), space, grid,
                    o.episodes, o.seed);
  const std::filesystem::path csv = dir / "eval.csv";
  write_eval_csv(csv, space, summary);
  fmt::print("grid {}: {} points x {} episodes (seed {})\n", o.grid, grid.size(), o.episodes,
             o.seed);
  print_table(space, summary);
  fmt::print("eval_csv: {}\n", csv.string());
  fmt::print("in_dist_return: {}\nood_return: {}\n", format_return(summary.in_dist_return),
             format_return(summary.ood_return));
  return 0;
}

const RegisterCommand command{
    "eval", "Evaluate a trained run over a grid of contexts (writes RUN_DIR/eval.csv)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<EvalOptions>();
      app.add_option("run_dir", o->run_dir, "Run folder of a finished `bcpo train`")->required();
      app.add_option("--grid", o->grid,
                     "in, ood, extreme (9 points of each feature's range) or A:B:STEP (scale "
                     "factors of each feature's default)")
          ->capture_default_str();
      app.add_option("--episodes", o->episodes, "Episodes per grid point")->capture_default_str();
      app.add_option("--seed", o->seed, "Seed of the episodes' resets")->capture_default_str();
      return [o]() -> int { return run_eval(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
