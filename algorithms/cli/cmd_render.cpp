// bcpo render RUN... [--context kappa=0.5 ...] [--grid G] [--backend E ...] [--episodes N]
// [--seed S] [--steps N] [--size WxH] [--fps N] [--columns C] --out FILE: videos of trained
// policies, one tile per (run, backend, context), side by side: the contexts across, the runs
// and backends down. Each tile replays the episodes `bcpo eval` runs at that context (the same
// reset seeds, the deterministic policy, z from the encoder as in evaluation), so a tile's
// return is the one eval.csv reports for its point with the same --episodes and --seed.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/engine_transfer.hpp"
#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/run_model.hpp"
#include "command.hpp"
#include "output.hpp"
#include "render_video.hpp"

namespace bcpo::cli {
namespace {

struct RenderOptions {
  std::vector<std::string> runs;
  std::vector<std::string> contexts;  // each "kappa=0.5" or "pole_length=1,pole_mass=0.2"
  std::string grid;
  std::vector<std::string> backends;
  int episodes = 1;
  std::uint64_t seed = 0;
  int steps = 0;
  int columns = 0;  // 0: one column per context
  VideoOptions video;
};

// "BCPO (kl)", "DR", "oracle": what a reader of the video calls the run's method.
std::string method_of(const RunModel& model) {
  const RunPlugin* encoder = model.run.plugin(PluginKind::encoder);
  const RunPlugin* agent = model.run.plugin(PluginKind::agent);
  const std::string agent_name = agent != nullptr ? agent->name : "";
  if (encoder == nullptr)
    return agent_name;
  std::string method = encoder->name == "dr"       ? "DR"
                       : encoder->name == "oracle" ? "oracle"
                                                   : "BCPO (" + encoder->name + ")";
  return agent_name.empty() ? method : method + ", " + agent_name;
}

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto comma = text.find(',', start);
    out.push_back(
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos)
      break;
    start = comma + 1;
  }
  return out;
}

// The contexts of the tiles: --context items, or the points of --grid, or the default.
std::vector<Context> tile_contexts(const RenderOptions& o, const ContextSpace& space) {
  if (!o.contexts.empty() && !o.grid.empty())
    throw Error("give --context or --grid, not both");
  std::vector<Context> out;
  if (!o.grid.empty()) {
    for (const GridPoint& p : make_context_grid(space, o.grid))
      out.push_back(p.context);
    return out;
  }
  for (const std::string& item : o.contexts) {
    Context c;
    try {
      c = space.make(parse_context_assignments(split_commas(item)));
      space.validate(c);
    } catch (const std::exception& e) {
      throw Error("--context " + item + ": " + e.what());
    }
    out.push_back(c);
  }
  if (out.empty())
    out.push_back(space.defaults());
  return out;
}

// The run folder's last two names ("humanoid_bcpo/seed0"), for the tile's label.
std::string short_run_name(const std::filesystem::path& dir) {
  std::filesystem::path p = dir.lexically_normal();
  if (p.filename().empty())
    p = p.parent_path();
  const std::filesystem::path parent = p.parent_path().filename();
  return parent.empty() ? p.filename().string() : (parent / p.filename()).string();
}

// "kappa=0.5", "pole_mass=0.1 pole_length=1 cart_mass=1" (a mixture's engine left out: the
// method line names it).
std::string context_text(const ContextSpace& space, const Context& context) {
  std::string text;
  for (std::size_t k = 0; k < space.size(); ++k) {
    if (!space[k].categorical())
      text += fmt::format("{}{}={:.3g}", text.empty() ? "" : " ", space[k].name, context.values[k]);
  }
  return text;
}

std::size_t method_count(const std::vector<RunModel>& models, const std::string& method) {
  return static_cast<std::size_t>(std::count_if(
      models.begin(), models.end(), [&](const RunModel& m) { return method_of(m) == method; }));
}

int run_render(const RenderOptions& o) {
  if (o.runs.empty())
    throw Error("give at least one RUN folder (bcpo env TASK --render FILE previews a task)");
  if (o.episodes < 1)
    throw Error(fmt::format("--episodes must be >= 1, got {}", o.episodes));
  if (o.steps < 0)
    throw Error(fmt::format("--steps must be >= 0, got {}", o.steps));
  (void)parse_size(o.video.size);  // a bad size fails before any episode runs
  std::vector<RunModel> models;
  for (const auto& run : o.runs)
    models.push_back(load_run_model(run));
  const std::string task = models.front().run.eval_env->info().task;
  for (std::size_t i = 1; i < models.size(); ++i) {
    const std::string other = models[i].run.eval_env->info().task;
    if (other != task)
      throw Error(fmt::format("{} is a {} run, {} a {} run: tile runs of one task", o.runs[i],
                              other, o.runs.front(), task));
  }
  std::vector<std::string> backends;
  for (const auto& b : o.backends)
    for (const auto& part : split_commas(b))
      backends.push_back(part);
  if (backends.empty())
    backends.push_back("");  // each run's own

  const std::vector<Context> contexts = tile_contexts(o, models.front().run.context_space);
  const auto seeds = evaluation_episode_seeds(o.seed, o.episodes);
  std::vector<Tile> tiles;
  try {
    for (std::size_t r = 0; r < models.size(); ++r) {
      RunModel& model = models[r];
      const std::string method = method_of(model);
      for (const std::string& backend : backends) {
        const TransferEnv transfer = env_on_backend(model, backend);
        Env& env = *transfer.env;
        const EnvInfo& info = env.info();
        const ContextSpace& space = model.run.context_space;
        ContextualPolicy policy(model.run.agent.get(), model.run.encoder.get(), space,
                                static_cast<int>(info.observation_space.dim()),
                                static_cast<int>(info.action_space.dim()), model.run.window);
        PolicyEpisodes episodes(env, policy);
        for (const Context& base : contexts) {
          Context context = base;
          // A mixture run drawn on one engine: that engine's index in its own context.
          if (const auto engine = transfer.grid_space.find(kEngineFeature))
            context.values[*engine] = transfer.grid_space[*engine].default_value;
          Tile tile;
          if (models.size() > 1 && method_count(models, method) > 1)
            tile.labels.push_back({"", short_run_name(o.runs[r])});  // two runs of a method
          tile.labels.push_back({"", method + " on " + transfer.backend});
          tile.labels.push_back({"", info.task + ", " + context_text(space, context)});
          TileRecorder recorder(tile, env, steps_per_frame(info, o.video.fps), o.steps);
          for (std::size_t e = 0; e < seeds.size(); ++e) {
            const double ret =
                episodes.run(context, seeds[e], false, recorder.observer(static_cast<int>(e)));
            recorder.end_episode(ret);
          }
          std::string returns;
          for (double x : tile.returns)
            returns += (returns.empty() ? "" : ", ") + format_return(x);
          fmt::print("tile {}: {} ({}) on {} at {}: return {} ({})\n", tiles.size() + 1, o.runs[r],
                     method, transfer.backend, space.format(context), returns, tile.ending);
          tiles.push_back(std::move(tile));
        }
      }
    }
  } catch (...) {
    rethrow_as_core_error();  // while the plugins that may have thrown are loaded
  }
  const int columns = o.columns > 0 ? o.columns : static_cast<int>(contexts.size());
  fmt::print("{}\n", write_video(*models.front().registry, tiles, columns, o.video));
  return 0;
}

const RegisterCommand command{
    "render",
    "Video of trained policies: one tile per run, backend and context, side by side (.mp4, "
    ".gif, .png strip)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<RenderOptions>();
      app.add_option("runs", o->runs, "Run folders (several: tiled one under the other)");
      app.add_option("--context", o->contexts,
                     "A context per tile, e.g. kappa=0.5 or pole_length=1,pole_mass=0.2 "
                     "(repeatable; other features at their defaults)");
      app.add_option("--grid", o->grid,
                     "The tiles' contexts from a grid: in, ood, extreme, A:B:STEP");
      app.add_option("--backend", o->backends,
                     "Simulate on these backends (repeatable or comma-separated; default: each "
                     "run's own)");
      app.add_option("--episodes", o->episodes, "Episodes per tile, one after another")
          ->capture_default_str();
      app.add_option("--seed", o->seed, "Evaluation seed (the same episodes as bcpo eval --seed)")
          ->capture_default_str()
          ->check(seed_value());
      app.add_option("--steps", o->steps, "Stop each episode after this many steps (0: its end)")
          ->capture_default_str();
      app.add_option("--columns", o->columns, "Tiles per row (default: one per context)");
      add_video_options(app, o->video, "--out", true);
      return [o]() -> int { return run_render(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
