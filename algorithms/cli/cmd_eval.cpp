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
#include "output.hpp"

namespace bcpo::cli {
namespace {

int run_eval(const GridRunOptions& o) {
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
  print_grid_table(space, summary);
  fmt::print("eval_csv: {}\n", csv.string());
  fmt::print("in_dist_return: {}\nood_return: {}\n", format_return(summary.in_dist_return),
             format_return(summary.ood_return));
  return 0;
}

const RegisterCommand command{
    "eval", "Evaluate a trained run over a grid of contexts (writes RUN_DIR/eval.csv)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<GridRunOptions>();
      add_grid_run_options(app, *o);
      return [o]() -> int { return run_eval(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
