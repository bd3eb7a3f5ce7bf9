// bcpo embed RUN_DIR [--grid in|ood|extreme|A:B:STEP] [--episodes N] [--seed S]: the latent z
// the trained encoder infers at each grid context, one row per episode, in RUN_DIR/embedding.csv
// (for plotting the learned embedding against the true context), and how much z says about the
// context (a cross-validated linear probe per feature, z's ordering of it, the within-cluster
// share of its variance: bcpo/embedding_stats.hpp) in RUN_DIR/embedding_summary.json. With
// --snapshot S, the model of step S and both files in RUN_DIR/snapshots/step_<S>/.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/embedding_stats.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/io.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/run_model.hpp"
#include "command.hpp"
#include "output.hpp"

namespace bcpo::cli {
namespace {

std::string encoder_name(const ConfigNode& config) {
  const ConfigNode* section = config.find("encoder");
  const ConfigNode* name = section != nullptr ? section->find("name") : nullptr;
  return name != nullptr && name->is_scalar() ? name->text() : std::string("?");
}

// --actions sampled: the episodes act as in training (sampled actions and z), and z is the mean
// of q over those windows, what the held-out I(C;Z) estimate reads; its files get a suffix.
int run_embed(const GridRunOptions& o, bool sampled_actions) {
  if (o.episodes < 1)
    throw Error(fmt::format("--episodes must be >= 1, got {}", o.episodes));
  const std::filesystem::path dir = output_folder(o);
  // Both outputs are checked before the episodes run: neither is replaced unless both can be.
  const std::string stem = sampled_actions ? "embedding_sampled" : "embedding";
  const std::filesystem::path csv = dir / (stem + ".csv");
  const std::filesystem::path summary = dir / (stem + "_summary.json");
  check_replaceable(csv);
  check_replaceable(summary);
  RunModel model = load_run_model(o.run_dir, o.snapshot);
  Encoder* encoder = model.run.encoder.get();
  if (encoder == nullptr)
    throw Error(dir.string() + ": the run has no encoder (no encoder section): nothing to embed");
  if (encoder->latent_dim() == 0) {
    throw Error(fmt::format("encoder '{}' has no latent (latent_dim 0): nothing to embed",
                            encoder_name(model.config)));
  }
  const ContextSpace& space = model.run.context_space;
  const std::vector<GridPoint> grid = make_context_grid(space, o.grid);
  Env& env = *model.run.eval_env;
  const EnvInfo& info = env.info();
  const int action_dim = static_cast<int>(info.action_space.dim());
  ContextualPolicy policy(model.run.agent.get(), encoder, space,
                          static_cast<int>(info.observation_space.dim()), action_dim,
                          model.run.window);

  // The same reset seeds at every point, as in `bcpo eval`.
  Rng rng = Rng::derive(o.seed, "embed");
  std::vector<std::uint64_t> episode_seeds(static_cast<std::size_t>(o.episodes));
  for (auto& s : episode_seeds)
    s = rng.next_u64();

  std::string text;
  for (const ContextFeature& f : space.features())
    text += fmt::format("context_{},", f.name);
  text += "in_train,episode";
  for (int i = 0; i < policy.latent_dim(); ++i)
    text += fmt::format(",z{}", i);
  text += '\n';

  PolicyEpisodes runner(env, policy, sampled_actions);
  std::size_t rows = 0;
  const Eigen::Index total_rows = static_cast<Eigen::Index>(grid.size() * episode_seeds.size());
  Eigen::MatrixXd contexts(total_rows, static_cast<Eigen::Index>(space.size()));
  Eigen::MatrixXd latents(total_rows, policy.latent_dim());
  std::vector<int> point_of_row;
  for (const GridPoint& point : grid) {
    for (std::size_t e = 0; e < episode_seeds.size(); ++e) {
      // A window encoder's z is final once its window is full (or the episode ended first);
      // a window-free one's is known at the start.
      try {
        runner.run(point.context, episode_seeds[e], /*until_window_full=*/true);
      } catch (...) {
        rethrow_as_core_error();  // while the plugins that may have thrown are loaded
      }
      for (double v : point.context.values)
        text += fmt::format("{:.6g},", v);
      text += fmt::format("{},{}", point.in_train ? 1 : 0, e);
      const auto row = static_cast<Eigen::Index>(rows);
      for (std::size_t j = 0; j < point.context.values.size(); ++j)
        contexts(row, static_cast<Eigen::Index>(j)) = point.context.values[j];
      const std::span<const float> z =
          sampled_actions ? std::span<const float>(policy.latent_mean().data(),
                                                   static_cast<std::size_t>(policy.latent_dim()))
                          : policy.latent();
      for (std::size_t j = 0; j < z.size(); ++j) {
        text += fmt::format(",{:.7g}", z[j]);
        latents(row, static_cast<Eigen::Index>(j)) = z[j];
      }
      text += '\n';
      point_of_row.push_back(static_cast<int>(&point - grid.data()));
      ++rows;
    }
  }
  std::vector<std::string> names;
  for (const ContextFeature& f : space.features())
    names.push_back(f.name);
  const EmbeddingStats stats = embedding_stats(contexts, latents, point_of_row, names);
  write_file_atomically(csv, text);
  write_file_atomically(
      summary, embedding_stats_json(stats, sampled_actions ? o.grid + "+sampled" : o.grid));
  fmt::print("embedding_csv: {}\nrows: {} ({} points x {} episodes)\nlatent_dim: {}\n",
             csv.string(), rows, grid.size(), o.episodes, policy.latent_dim());
  const auto number = [](double x) { return std::isfinite(x) ? fmt::format("{:.3f}", x) : "n/a"; };
  for (const FeatureProbe& f : stats.features) {
    fmt::print("{}: probe_r2 {} (linear, {}-fold cross-validated), pc1_rank_correlation {}\n",
               f.feature, number(f.probe_r2), stats.folds, number(f.pc1_rank_correlation));
  }
  fmt::print("within_fraction: {} (within-point variance {} of total {})\nembedding_summary: {}\n",
             number(stats.within_fraction()), number(stats.within_point_variance),
             number(stats.total_variance), summary.string());
  return 0;
}

const RegisterCommand command{
    "embed", "Write the encoder's latent z over a grid of contexts (RUN_DIR/embedding.csv)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<GridRunOptions>();
      auto actions = std::make_shared<std::string>("mean");
      o->episodes = 20;
      add_grid_run_options(app, *o);
      app.add_option("--actions", *actions,
                     "mean: the deterministic policy, as in evaluation; sampled: sampled actions "
                     "and z, as in training (z is then q's mean over those windows; files "
                     "embedding_sampled.csv and embedding_sampled_summary.json)")
          ->check(CLI::IsMember({"mean", "sampled"}))
          ->capture_default_str();
      return [o, actions]() -> int { return run_embed(*o, *actions == "sampled"); };
    }};

}  // namespace
}  // namespace bcpo::cli
