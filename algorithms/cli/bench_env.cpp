// bcpo bench env TASK [--backend B] [--steps N] [--repeats R] [--json]: the cost of an env's
// step() over the bare physics engine.
//
// With --backend mixture [--backends a,b,c] [--weights wa,wb,wc]: the mixture's env steps/s,
// episodes on engines drawn with the weights, against each engine alone on the same actions,
// and the rate the mixture would have if it added no cost: N / sum_i(n_i / r_i), n_i the steps
// that engine i simulated and r_i its rate alone (the time-weighted, harmonic mean), beside
// the plain weighted mean of the rates.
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

#include <fmt/format.h>

#include "bcpo/config.hpp"
#include "bcpo/context_sampler.hpp"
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
  std::vector<std::string> backends{"mujoco", "bullet", "box2d"};  // of a mixture
  std::vector<double> weights;                                     // of a mixture
  int steps = 20000;
  int repeats = 5;
};

std::shared_ptr<Env> make(const Registry& registry, const EnvBenchOptions& o, bool raw) {
  const Location where{"command line", 0, 0};
  ConfigNode node = task_env_section(o.task, o.backend);
  if (o.backend == "mixture") {
    ConfigNode list = ConfigNode::sequence(where), weights = ConfigNode::sequence(where);
    for (const auto& b : o.backends)
      list.push_back(ConfigNode::scalar(b, where));
    node.set("backends", list, where);
    for (double w : o.weights)
      weights.push_back(ConfigNode::scalar(fmt::format("{}", w), where));
    if (!o.weights.empty())
      node.set("weights", weights, where);
  }
  if (raw)
    node.set("raw_physics", ConfigNode::scalar("true", where), where);
  return registry.make_env(node);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<float> random_actions(const EnvInfo& info, int steps) {
  const std::size_t dim = info.action_space.dim();
  std::vector<float> actions(static_cast<std::size_t>(steps) * dim);
  Rng rng = Rng::derive(0, "bench-env-actions");
  for (std::size_t i = 0; i < actions.size(); ++i) {
    const std::size_t j = i % dim;
    actions[i] =
        static_cast<float>(rng.uniform(info.action_space.low[j], info.action_space.high[j]));
  }
  return actions;
}

template <class Body>
double seconds(const Body& body) {
  const auto start = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

bench::Figures mixture_bench(const Registry& registry, const EnvBenchOptions& o) {
  const std::shared_ptr<Env> mixture = make(registry, o, false);
  const EnvInfo& info = mixture->info();
  const ContextSpace& space = info.context_space;
  const ContextFeature& engine_feature = space[space.index_of(kEngineFeature)];
  std::vector<std::shared_ptr<Env>> parts;
  for (const auto& b : o.backends) {
    EnvBenchOptions single = o;
    single.backend = b;
    parts.push_back(make(registry, single, false));
  }
  const std::vector<float> actions = random_actions(info, o.steps);
  const std::size_t dim = info.action_space.dim();
  const auto action = [&](int i) {
    return std::span<const float>(actions.data() + static_cast<std::size_t>(i) * dim, dim);
  };
  // The engine of each episode, drawn before timing as a sampler would draw it.
  std::vector<int> engines;
  Rng rng = Rng::derive(0, "bench-env-engines");
  for (int i = 0; i < o.steps + 1; ++i)
    engines.push_back(static_cast<int>(draw_category(engine_feature, rng)));

  Eigen::VectorXf obs;
  StepResult result;
  std::vector<double> steps_on(parts.size(), 0.0);
  // Every episode sets its context, as training does, in the mixture and alone.
  const auto run_mixture = [&] {
    std::fill(steps_on.begin(), steps_on.end(), 0.0);
    Context c = space.defaults();
    std::size_t episode = 0;
    mixture->seed(0);
    int i = 0;
    while (i < o.steps) {
      c.values.back() = engines[episode++];
      mixture->set_context(c);
      mixture->reset(obs);
      do {
        mixture->step(action(i++), result);
        steps_on[static_cast<std::size_t>(c.values.back())] += 1;
      } while (!result.done() && i < o.steps);
    }
  };
  const auto run_part = [&](Env& env) {
    const Context c = env.info().context_space.defaults();
    env.seed(0);
    int i = 0;
    while (i < o.steps) {
      env.set_context(c);
      env.reset(obs);
      do {
        env.step(action(i++), result);
      } while (!result.done() && i < o.steps);
    }
  };
  run_mixture();  // warm-up; counts the steps on each engine
  for (auto& p : parts)
    run_part(*p);
  std::vector<double> mixture_times;
  std::vector<std::vector<double>> part_times(parts.size());
  for (int r = 0; r < o.repeats; ++r) {  // interleaved, so drift hits all alike
    mixture_times.push_back(seconds(run_mixture));
    for (std::size_t k = 0; k < parts.size(); ++k)
      part_times[k].push_back(seconds([&] { run_part(*parts[k]); }));
  }
  bench::Figures figures;
  const double mixture_sps = o.steps / median(mixture_times);
  figures.emplace_back("env_steps_per_second", mixture_sps);
  double expected_time = 0, weighted_mean = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const double rate = o.steps / median(part_times[k]);
    const double share = steps_on[k] / o.steps;
    figures.emplace_back(o.backends[k] + "_env_steps_per_second", rate);
    figures.emplace_back(o.backends[k] + "_share_of_steps", share);
    figures.emplace_back(o.backends[k] + "_weight",
                         engine_feature.category_probability(static_cast<double>(k)));
    expected_time += steps_on[k] / rate;
    weighted_mean += engine_feature.category_probability(static_cast<double>(k)) * rate;
  }
  const double expected = o.steps / expected_time;
  figures.emplace_back("expected_steps_per_second", expected);
  figures.emplace_back("weighted_mean_steps_per_second", weighted_mean);
  figures.emplace_back("ratio_to_expected", mixture_sps / expected);
  return figures;
}

bench::Figures env_bench(const EnvBenchOptions& o) {
  const Registry registry(Registry::default_search_path());
  if (o.backend == "mixture")
    return mixture_bench(registry, o);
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
  const std::vector<float> actions = random_actions(info, o.steps);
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
      app.add_option("--backends", o->backends, "The engines of a mixture")
          ->delimiter(',')
          ->capture_default_str();
      app.add_option("--weights", o->weights, "The mixture's engine weights (default: equal)")
          ->delimiter(',');
      app.add_option("--steps", o->steps, "Env steps per repeat")
          ->check(positive())
          ->capture_default_str();
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(positive())
          ->capture_default_str();
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        print_figures(env_bench(*o), *json);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
