// bcpo embed RUN_DIR [--grid in|ood|extreme|A:B:STEP] [--episodes N] [--seed S]: the latent z
// the trained encoder infers at each grid context, one row per episode, in RUN_DIR/embedding.csv
// (for plotting the learned embedding against the true context).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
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

int run_embed(const GridRunOptions& o) {
  if (o.episodes < 1)
    throw Error(fmt::format("--episodes must be >= 1, got {}", o.episodes));
  const std::filesystem::path dir(o.run_dir);
  RunModel model = load_run_model(dir);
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
                          static_cast<int>(info.observation_space.dim()), action_dim);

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

  PolicyEpisodes runner(env, policy);
  std::size_t rows = 0;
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
      for (float z : policy.latent())
        text += fmt::format(",{:.7g}", z);
      text += '\n';
      ++rows;
    }
  }
  const std::filesystem::path csv = dir / "embedding.csv";
  write_file_atomically(csv, text);
  fmt::print("embedding_csv: {}\nrows: {} ({} points x {} episodes)\nlatent_dim: {}\n",
             csv.string(), rows, grid.size(), o.episodes, policy.latent_dim());
  return 0;
}

const RegisterCommand command{
    "embed", "Write the encoder's latent z over a grid of contexts (RUN_DIR/embedding.csv)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<GridRunOptions>();
      o->episodes = 20;
      add_grid_run_options(app, *o);
      return [o]() -> int { return run_embed(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
