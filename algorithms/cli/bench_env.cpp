// bcpo bench env TASK [--backend B] [--steps N] [--repeats R] [--json]: the cost of an env's
// step() over the bare physics engine.
//
// The backend must offer the boolean config key `raw_physics` (the mujoco backend does): an env
// made with raw_physics: true runs, per step(), only the engine's own step function frame_skip
// times on the same model, with no observation, reward or termination. Both envs get the same
// seed and the same pre-drawn random actions, and the raw one is reset at exactly the steps where
// the full env's episodes ended, so both simulate the very same trajectory and the difference in
// time is the env's own overhead (observation, reward, health and instability checks, resets'
// bookkeeping).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/rng.hpp"
#include "bench_output.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

struct EnvBenchOptions {
  std::string task;
  std::string backend = "mujoco";
  int steps = 20000;
  int repeats = 5;
};

std::shared_ptr<Env> make(const Registry& registry, const EnvBenchOptions& o, bool raw) {
  const Location where{"command line", 0, 0};
  ConfigNode node = ConfigNode::map(where);
  node.set("backend", ConfigNode::scalar(o.backend, where), where);
  node.set("task", ConfigNode::scalar(o.task, where), where);
  if (raw)
    node.set("raw_physics", ConfigNode::scalar("true", where), where);
  return registry.make_env(node);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

bench::Figures env_bench(const EnvBenchOptions& o) {
  const Registry registry(Registry::default_search_path());
  const PluginRecord& record = registry.find(PluginKind::env_backend, o.backend);
  if (!record.entry.schema.find("raw_physics")) {
    throw Error("bench env: backend '" + o.backend +
                "' has no raw_physics mode to time its bare physics against");
  }
  const std::shared_ptr<Env> env = make(registry, o, false);
  const std::shared_ptr<Env> raw = make(registry, o, true);
  const EnvInfo& info = env->info();

  // The actions, drawn before timing.
  const std::size_t dim = info.action_space.dim();
  std::vector<float> actions(static_cast<std::size_t>(o.steps) * dim);
  Rng rng = Rng::derive(0, "bench-env-actions");
  for (std::size_t i = 0; i < actions.size(); ++i) {
    const std::size_t j = i % dim;
    actions[i] =
        static_cast<float>(rng.uniform(info.action_space.low[j], info.action_space.high[j]));
  }
  const auto action = [&](int i) {
    return std::span<const float>(actions.data() + static_cast<std::size_t>(i) * dim, dim);
  };

  Eigen::VectorXf obs;
  StepResult result;
  std::vector<char> ends(static_cast<std::size_t>(o.steps), 0);  // episode ended after step i
  const auto run_env = [&] {
    env->seed(0);
    env->reset(obs);
    for (int i = 0; i < o.steps; ++i) {
      env->step(action(i), result);
      if (result.done()) {
        ends[static_cast<std::size_t>(i)] = 1;
        env->reset(obs);
      }
    }
  };
  const auto run_raw = [&] {
    raw->seed(0);
    raw->reset(obs);
    for (int i = 0; i < o.steps; ++i) {
      raw->step(action(i), result);
      if (ends[static_cast<std::size_t>(i)] || result.done())
        raw->reset(obs);
    }
  };
  const auto seconds = [](const auto& body) {
    const auto start = std::chrono::steady_clock::now();
    body();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  run_env();  // warm-up; records where the episodes end
  run_raw();
  std::vector<double> env_times, raw_times;
  for (int r = 0; r < o.repeats; ++r) {  // interleaved, so drift hits both alike
    env_times.push_back(seconds(run_env));
    raw_times.push_back(seconds(run_raw));
  }
  int episodes = 0;
  for (char e : ends)
    episodes += e;

  const double env_sps = o.steps / median(env_times);
  const double physics_sps = static_cast<double>(o.steps) * info.frame_skip / median(raw_times);
  return {{"env_steps_per_second", env_sps},
          {"physics_steps_per_second", physics_sps},
          {"ratio", env_sps * info.frame_skip / physics_sps},
          {"frame_skip", static_cast<double>(info.frame_skip)},
          {"episodes", static_cast<double>(episodes)}};
}

const RegisterBench env_bench_registration{
    "env", "An env's step() against the bare physics steps of the same model (one thread)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<EnvBenchOptions>();
      auto json = std::make_shared<bool>(false);
      app.add_option("task", o->task, "Task, e.g. hopper")->required();
      app.add_option("--backend", o->backend, "Env backend plugin")->capture_default_str();
      app.add_option("--steps", o->steps, "Env steps per repeat")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        print_figures(env_bench(*o), *json);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
