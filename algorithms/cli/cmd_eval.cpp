// bcpo eval RUN_DIR [--grid in|ood|extreme|A:B:STEP] [--episodes N] [--seed S] [--backend B]:
// evaluate a trained run's model over a grid of contexts with the deterministic policy, write
// an eval CSV and print a table and the in-distribution / OOD returns.
//
// --backend evaluates on another physics backend: the same task and context grid, the env
// section rebuilt for that backend from the keys it also declares (the others, the trained
// backend's own, are listed and dropped). A run trained on the mixture keeps its env and pins
// the engine feature instead. The CSV is RUN_DIR/eval.csv on the run's own backend and
// RUN_DIR/eval_<backend>.csv on another (so engines sit side by side), with _<grid> added for a
// grid other than the run's own train.eval_grid (eval_extreme.csv); every evaluation is also
// recorded in RUN_DIR/eval_summary.json under its backend and grid.
//
// --z-from A asks whether the agent uses its latent: every grid point is evaluated with z pinned
// to the mean z the encoder infers at context A x each feature's default (for kappa, kappa = A;
// over --episodes windows), instead of the z it infers there. The CSV gets the suffix
// _zfrom<A> and the summary entry the grid name "<grid>+z_from=<A>".
//
// --snapshot S evaluates the model the run had at step S (train.snapshot_every) and writes the
// CSV and eval_summary.json in RUN_DIR/snapshots/step_<S>/ instead.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "bcpo/engine_transfer.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/io.hpp"
#include "bcpo/run_model.hpp"
#include "bcpo/text.hpp"
#include "command.hpp"
#include "output.hpp"

namespace bcpo::cli {
namespace {

struct EvalOptions : GridRunOptions {
  std::string backend;  // empty: the run's own
  std::optional<double> z_from;
};

// The grid of the run's final evaluation (train.eval_grid; "ood" when the config does not say).
std::string run_eval_grid(const ConfigNode& config) {
  const ConfigNode* train = config.find("train");
  const ConfigNode* grid = train != nullptr ? train->find("eval_grid") : nullptr;
  return grid != nullptr && grid->is_scalar() ? grid->text() : std::string("ood");
}

// The context at scale factor `scale` of every real-valued feature's default (a categorical
// keeps its default), validated against the features' valid ranges.
Context scaled_default_context(const ContextSpace& space, double scale) {
  Context context;
  for (const ContextFeature& f : space.features())
    context.values.push_back(f.categorical() ? f.default_value : scale * f.default_value);
  try {
    space.validate(context);
  } catch (const std::exception& e) {
    throw Error(fmt::format("--z-from {}: {}", scale, e.what()));
  }
  return context;
}

int run_eval(const EvalOptions& o) {
  if (o.episodes < 1)
    throw Error(fmt::format("--episodes must be >= 1, got {}", o.episodes));
  const std::filesystem::path dir = output_folder(o);
  RunModel model = load_run_model(o.run_dir, o.snapshot);
  const ContextSpace& space = model.run.context_space;
  const EnvInfo& trained = model.run.eval_env->info();
  TransferEnv transfer = env_on_backend(model, o.backend);
  std::shared_ptr<Env> env = transfer.env;
  const std::string& backend = transfer.backend;
  const ContextSpace& grid_space = transfer.grid_space;
  if (!transfer.dropped_keys.empty()) {
    fmt::print("backend {}: not used by {}: {}\n", trained.backend, backend,
               join(transfer.dropped_keys));
  }

  // The summary this evaluation joins is read first: a damaged one fails here, before eval.csv
  // is replaced and the two disagree.
  check_eval_summary(dir / "eval_summary.json");
  std::vector<GridPoint> grid = make_context_grid(grid_space, o.grid);
  // In or out of distribution by the run's own train ranges (a pinned engine may lie outside).
  for (GridPoint& p : grid)
    p.in_train = in_train_range(space, p.context);
  GridSummary summary;
  std::string grid_name = o.grid,
              csv_stem = backend == trained.backend ? std::string("eval") : "eval_" + backend;
  // eval.csv holds the run's own final grid (train.eval_grid): another grid gets a file of its
  // own, so that evaluating the extreme set does not replace what the training wrote.
  if (o.grid != run_eval_grid(model.config))
    csv_stem += "_" + file_name_safe(o.grid);
  try {
    std::vector<float> pinned;
    if (o.z_from) {
      const Context source = scaled_default_context(grid_space, *o.z_from);
      pinned = mean_latent_at(*env, *model.run.agent, model.run.encoder.get(), space, source,
                              o.episodes, o.seed, model.run.window);
      const std::string scale = fmt::format("{:g}", *o.z_from);
      grid_name += "+z_from=" + scale;
      csv_stem += "_zfrom" + scale;
      std::string values;
      for (float z : pinned)
        values += fmt::format("{}{:.4g}", values.empty() ? "" : ", ", z);
      fmt::print("z pinned to the mean z at {} (over {} windows): [{}]\n", space.format(source),
                 o.episodes, values);
    }
    summary = evaluate_grid(*env, *model.run.agent, model.run.encoder.get(), space, grid,
                            o.episodes, o.seed, pinned, model.run.window);
  } catch (...) {
    rethrow_as_core_error();  // while the plugins that may have thrown are loaded
  }
  const std::filesystem::path csv = dir / (csv_stem + ".csv");
  check_replaceable(csv);
  write_eval_csv(csv, space, summary, backend);
  record_eval_summary(dir / "eval_summary.json", backend, grid_name, summary, o.episodes, o.seed);
  fmt::print("backend {}{}, grid {}: {} points x {} episodes (seed {})\n", backend,
             backend == trained.backend ? "" : " (trained on " + trained.backend + ")", grid_name,
             grid.size(), o.episodes, o.seed);
  print_grid_table(space, summary);
  fmt::print("eval_csv: {}\n", csv.string());
  fmt::print("in_dist_return: {}\nood_return: {}\n", format_return(summary.in_dist_return),
             format_return(summary.ood_return));
  return 0;
}

const RegisterCommand command{
    "eval",
    "Evaluate a trained run over a grid of contexts, on its backend or another (writes "
    "RUN_DIR/eval.csv or eval_<backend>.csv, and eval_summary.json)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<EvalOptions>();
      add_grid_run_options(app, *o);
      app.add_option("--backend", o->backend,
                     "Evaluate on this env backend (default: the run's own); a mixture run pins "
                     "its engine feature to it");
      app.add_option("--z-from", o->z_from,
                     "Pin the agent's z to the mean z inferred at this scale factor of each "
                     "feature's default (for kappa, kappa itself) at every grid point: does the "
                     "agent use z?");
      return [o]() -> int { return run_eval(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
