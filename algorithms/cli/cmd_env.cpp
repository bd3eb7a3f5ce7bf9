// bcpo env TASK [--backend B] [--seed S] [--steps N] [feature=value ...] [--render FILE]: build
// one env through the registry, roll out a uniform random policy (or zero actions) and print one
// JSON object (spaces, context, total mass, episode returns, speed); --render draws the rollout
// into a video (the line saying so goes to stderr).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/rng.hpp"
#include "command.hpp"
#include "output.hpp"
#include "render_video.hpp"

namespace bcpo::cli {
namespace {

struct EnvCommandOptions {
  std::string task;
  std::string backend = "mujoco";
  std::uint64_t seed = 0;
  int steps = 1000;
  std::vector<std::string> features;
  VideoOptions video;  // --render FILE: a video of the rollout
  bool zero_actions = false;
};

int run_env_command(const EnvCommandOptions& o) {
  const Registry registry(Registry::default_search_path());
  ConfigNode node = task_env_section(o.task, o.backend);
  const std::shared_ptr<Env> env = registry.make_env(node);
  const EnvInfo& info = env->info();

  // Unknown names and values outside the validity bounds are ContextErrors naming the feature.
  env->set_context(info.context_space.make(parse_context_assignments(o.features)));
  env->seed(o.seed);

  const BoxSpace& space = info.action_space;
  Rng rng = Rng::derive(o.seed, "bcpo-env-random-policy");
  std::vector<float> action(space.dim());
  std::vector<double> returns;
  Eigen::VectorXf obs;
  StepResult result;
  double episode_return = 0.0;
  int episode_steps = 0;

  // --render: the rollout's states recorded as one tile, drawn after the rollout.
  Tile tile;
  std::optional<TileRecorder> recorder;
  EpisodeObserver observe;
  int episode = 0;
  if (!o.video.out.empty()) {
    (void)parse_size(o.video.size);
    std::string context;
    for (std::size_t k = 0; k < info.context_space.size(); ++k) {
      context += fmt::format("{}{}={:.3g}", context.empty() ? "" : " ", info.context_space[k].name,
                             env->context().values[k]);
    }
    tile.labels = {{"", info.backend + (o.zero_actions ? ", zero actions" : ", random actions")},
                   {"", info.task + ", " + context}};
    recorder.emplace(tile, *env, steps_per_frame(info, o.video.fps), 0);
  }

  const auto start = std::chrono::steady_clock::now();
  env->reset(obs);
  if (recorder) {
    observe = recorder->observer(episode);
    observe(0, 0.0, nullptr);
  }
  for (int i = 0; i < o.steps; ++i) {
    for (std::size_t j = 0; j < action.size(); ++j) {
      const bool bounded = std::isfinite(space.low[j]) && std::isfinite(space.high[j]);
      const float random = bounded ? static_cast<float>(rng.uniform(space.low[j], space.high[j]))
                                   : static_cast<float>(rng.uniform(-1.0, 1.0));
      action[j] = o.zero_actions ? 0.0f : random;
    }
    env->step(action, result);
    episode_return += result.reward;
    ++episode_steps;
    if (observe)
      observe(episode_steps, episode_return, &result);
    if (result.done()) {
      returns.push_back(episode_return);
      if (recorder)
        recorder->end_episode(episode_return);
      episode_return = 0.0;
      episode_steps = 0;
      if (i + 1 < o.steps) {
        env->reset(obs);
        if (recorder) {
          observe = recorder->observer(++episode);
          observe(0, 0.0, nullptr);
        }
      }
    }
  }
  if (recorder && episode_steps > 0)
    recorder->end_episode(episode_return);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::string context = "{";
  const Context& c = env->context();
  for (std::size_t i = 0; i < info.context_space.size(); ++i) {
    context += fmt::format("{}{}: {}", i ? ", " : "", json_string(info.context_space[i].name),
                           json_number(c.values[i]));
  }
  context += "}";
  std::string episodes = "[";
  for (std::size_t i = 0; i < returns.size(); ++i)
    episodes += (i ? ", " : "") + json_number(returns[i]);
  episodes += "]";

  fmt::print(
      "{{\"task\": {}, \"backend\": {}, \"obs_dim\": {}, \"act_dim\": {}, \"dt\": {}, "
      "\"frame_skip\": {}, \"max_steps\": {}, \"seed\": {}, \"steps\": {}, \"context\": {}, "
      "\"total_mass\": {}, \"episode_returns\": {}, \"unfinished_episode\": {{\"steps\": {}, "
      "\"return\": {}}}, \"steps_per_second\": {}}}\n",
      json_string(info.task), json_string(info.backend), info.observation_space.dim(),
      info.action_space.dim(), json_number(info.dt), info.frame_skip, info.max_steps, o.seed,
      o.steps, context, json_number(env->total_mass()), episodes, episode_steps,
      json_number(episode_return), json_number(seconds > 0 ? o.steps / seconds : 0.0));
  if (recorder) {
    std::fflush(stdout);
    // On stderr: stdout holds the JSON object only.
    fmt::print(stderr, "{}\n", write_video(registry, {tile}, 1, o.video));
  }
  return 0;
}

const RegisterCommand command{
    "env", "Build an env through the registry, roll out a random policy, print a JSON summary",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<EnvCommandOptions>();
      app.add_option("task", o->task, "Task, e.g. hopper, cartpole")->required();
      app.add_option("features", o->features,
                     "Context values as feature=value (e.g. kappa=1.5, pole_mass=0.2)");
      app.add_option("--backend", o->backend, "Env backend plugin")->capture_default_str();
      app.add_option("--seed", o->seed, "Seed of the env and of the random policy")
          ->check(seed_value())
          ->capture_default_str();
      app.add_option("--steps", o->steps, "Env steps in total (episodes restart when done)")
          ->check(positive())
          ->capture_default_str();
      add_video_options(app, o->video, "--render", false);
      app.add_flag("--zero-actions", o->zero_actions,
                   "Zero actions instead of random ones (a task preview: the body at rest)");
      return [o] { return run_env_command(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
