// The mixture backend: each episode on the engine its context names, exactly as that backend
// alone; engines drawn with their weights from the run's Rng; the engine feature reaching the
// oracle; mixtures of unlike backends refused at config time; checkpoint and resume.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "background_run.hpp"
#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"
#include "message_of.hpp"
#include "run_command.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const bcpo::Registry& registry() {
  static const bcpo::Registry r(
      {{BCPO_PROBE_PLUGIN_DIR, "test probes"}, {BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return r;
}

bool have(const std::string& backend) {
  return registry().try_find(bcpo::PluginKind::env_backend, backend) != nullptr;
}

std::shared_ptr<bcpo::Env> make_env(const std::string& yaml) {
  bcpo::ConfigNode root = bcpo::parse_yaml(yaml, "mixture.yaml");
  return registry().make_env(*root.find("env"));
}

std::string message_of_env(const std::string& yaml) {
  return bcpo::test::message_of<std::exception>([&] { make_env(yaml); });
}

struct Rollout {
  std::vector<float> values;  // every observation and reward, in order
};

Rollout roll(bcpo::Env& env, const bcpo::Context& context, std::uint64_t seed, int steps) {
  Rollout out;
  env.set_context(context);
  env.seed(seed);
  Eigen::VectorXf obs;
  env.reset(obs);
  out.values.assign(obs.data(), obs.data() + obs.size());
  bcpo::StepResult r;
  const std::size_t dim = env.info().action_space.dim();
  for (int t = 0; t < steps; ++t) {
    std::vector<float> action(dim, static_cast<float>(std::sin(0.7 * t)));
    env.step(action, r);
    out.values.insert(out.values.end(), r.observation.data(),
                      r.observation.data() + r.observation.size());
    out.values.push_back(static_cast<float>(r.reward));
    if (r.done())
      break;
  }
  return out;
}

// The mixture's context: the part's values, then the engine index.
bcpo::Context with_engine(bcpo::Context part, int engine) {
  part.values.push_back(engine);
  return part;
}

const char* kProbes = "env: {backend: mixture, backends: [probe_a, probe_b, probe_c]}\n";

}  // namespace

TEST_CASE("mixture: the engine is a categorical context feature after the task's own") {
  const auto env = make_env(kProbes);
  const bcpo::EnvInfo& info = env->info();
  CHECK(info.backend == "mixture");
  CHECK(info.task == "point");
  REQUIRE(info.context_space.size() == 2);
  CHECK(info.context_space[0].name == "gain");
  const bcpo::ContextFeature& engine = info.context_space[1];
  CHECK(engine.name == "engine");
  CHECK(engine.categorical());
  CHECK(engine.categories == std::vector<std::string>{"probe_a", "probe_b", "probe_c"});
  CHECK(engine.valid == bcpo::Range{0, 2});
  CHECK(engine.train == bcpo::Range{0, 2});
  CHECK(info.context_space.format(with_engine(info.context_space.defaults(), 0)) ==
        "gain=1 engine=probe_a");
  // Not an index, or past the last engine: refused by name.
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] {
               env->set_context(bcpo::Context{{1.0, 0.5}});
             }),
             Contains("'engine' = 0.5 is not a category index"));
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] {
               env->set_context(bcpo::Context{{1.0, 3.0}});
             }),
             Contains("outside its validity bounds [0, 2]"));
}

TEST_CASE("mixture: an episode runs on its context's engine exactly as that backend alone") {
  const auto mixture = make_env(kProbes);
  const std::vector<std::string> names{"probe_a", "probe_b", "probe_c"};
  std::vector<Rollout> alone;
  for (int engine = 0; engine < 3; ++engine) {
    const auto single = make_env("env: {backend: " + names[static_cast<std::size_t>(engine)] + "}");
    const bcpo::Context c{{1.5}};
    alone.push_back(roll(*single, c, 11, 30));
    const Rollout mixed = roll(*mixture, with_engine(c, engine), 11, 30);
    CHECK(mixed.values == alone.back().values);
    CHECK(mixture->context() == with_engine(c, engine));
  }
  CHECK(alone[0].values != alone[1].values);  // the parts do differ

  // The engine of the pending context takes effect at the next reset, not during an episode.
  bcpo::Env& mix = *mixture;
  mix.set_context(with_engine(bcpo::Context{{1.0}}, 1));
  mix.seed(3);
  Eigen::VectorXf obs;
  mix.reset(obs);
  CHECK(mix.total_mass() == 0.5);  // probe_b's marker
  mix.set_context(with_engine(bcpo::Context{{1.0}}, 2));
  CHECK(mix.context().values.back() == 1.0);
  bcpo::StepResult r;
  const float action[] = {0.0f};
  mix.step(action, r);
  CHECK(mix.total_mass() == 0.5);
  // After the episode ends, the next episode's engine shows.
  while (!r.done())
    mix.step(action, r);
  CHECK(mix.context().values.back() == 2.0);
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] { mix.step(action, r); }),
             Contains("outside an episode"));
}

TEST_CASE("mixture: real engines, each episode the engine's own (mujoco, bullet, box2d)") {
  std::vector<std::string> engines;
  for (const char* e : {"mujoco", "bullet", "box2d"}) {
    if (have(e))
      engines.push_back(e);
  }
  if (engines.size() < 2) {
    WARN("fewer than two engine backends built; nothing to mix");
    return;
  }
  std::string list;
  for (const auto& e : engines)
    list += (list.empty() ? "" : ", ") + e;
  const auto mixture =
      make_env("env: {backend: mixture, task: cartpole, max_steps: 200, backends: [" + list + "]}");
  const bcpo::ContextSpace& space = mixture->info().context_space;
  CHECK(space.size() == 4);
  bcpo::Context c = space.defaults();
  c.values[space.index_of("pole_mass")] = 0.15;
  for (std::size_t i = 0; i < engines.size(); ++i) {
    c.values.back() = static_cast<double>(i);
    bcpo::Context part = c;
    part.values.pop_back();
    const auto single =
        make_env("env: {backend: " + engines[i] + ", task: cartpole, max_steps: 200}");
    CHECK(roll(*mixture, c, 5, 40).values == roll(*single, part, 5, 40).values);
  }
}

TEST_CASE("mixture: the samplers draw the engines with their weights, from the run's Rng") {
  const auto env = make_env(
      "env: {backend: mixture, backends: [probe_a, probe_b, probe_c], "
      "weights: [0.5, 0.25, 0.25]}\n");
  for (const std::string sampler : {"uniform", "curriculum"}) {
    INFO(sampler);
    bcpo::ConfigNode root = bcpo::parse_yaml("context: {sampler: " + sampler + "}", "s.yaml");
    bcpo::ConfigNode& context = *root.find("context");
    const bcpo::SamplerArgs args{bcpo::configure_context_space(env->info().context_space, context)};
    const auto draw = [&](std::uint64_t seed) {
      auto s = registry().make_context_sampler(context, args);
      bcpo::Rng rng = bcpo::Rng::derive(seed, "context");
      std::vector<int> engines;
      for (int episode = 0; episode < 300; ++episode) {
        const bcpo::Context c = s->sample(rng);
        env->set_context(c);  // every draw is a valid context of the mixture
        engines.push_back(static_cast<int>(c.values.back()));
        s->observe(c, 1.0);
      }
      return engines;
    };
    const std::vector<int> first = draw(1);
    std::map<int, int> counts;
    for (int e : first)
      ++counts[e];
    // Binomial(300, p): mean 300p, within 4 standard deviations.
    const double p[] = {0.5, 0.25, 0.25};
    for (int e = 0; e < 3; ++e) {
      const double mean = 300 * p[e], sd = std::sqrt(300 * p[e] * (1 - p[e]));
      INFO("engine " << e << " drawn " << counts[e] << " times");
      CHECK(std::abs(counts[e] - mean) < 4 * sd);
    }
    CHECK(draw(1) == first);  // the same seed, the same engines
    CHECK(draw(2) != first);
  }
  // The density counts a category by its probability.
  bcpo::ConfigNode root = bcpo::parse_yaml("context: {sampler: uniform}", "s.yaml");
  bcpo::ConfigNode& context = *root.find("context");
  const bcpo::SamplerArgs args{bcpo::configure_context_space(env->info().context_space, context)};
  const auto uniform = registry().make_context_sampler(context, args);
  const double width = 2.0 - 0.5;  // gain's train range
  CHECK(uniform->probability(bcpo::Context{{1.0, 0.0}}) == Approx(0.5 / width));
  CHECK(uniform->probability(bcpo::Context{{1.0, 2.0}}) == Approx(0.25 / width));
  CHECK(uniform->probability(bcpo::Context{{1.0, 1.5}}) == 0.0);
}

TEST_CASE("mixture: context.train narrows the engines by name") {
  const auto env = make_env(kProbes);
  bcpo::ConfigNode root = bcpo::parse_yaml(
      "context:\n  sampler: uniform\n  train: {engine: [probe_b, probe_c]}\n", "s.yaml");
  bcpo::ConfigNode& context = *root.find("context");
  const bcpo::ContextSpace space =
      bcpo::configure_context_space(env->info().context_space, context);
  CHECK(space[1].train == bcpo::Range{1, 2});
  auto sampler = registry().make_context_sampler(context, bcpo::SamplerArgs{space});
  bcpo::Rng rng(4);
  for (int i = 0; i < 100; ++i)
    CHECK(sampler->sample(rng).values.back() >= 1.0);

  bcpo::ConfigNode bad = bcpo::parse_yaml("context: {train: {engine: probe_z}}\n", "bad.yaml");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] {
               bcpo::configure_context_space(env->info().context_space, *bad.find("context"));
             }),
             Contains("bad.yaml:1") && Contains("unknown category 'probe_z'") &&
                 Contains("did you mean 'probe_a'?"));
  bcpo::ConfigNode gap =
      bcpo::parse_yaml("context: {train: {engine: [probe_a, probe_c]}}\n", "gap.yaml");
  CHECK_THAT(bcpo::test::message_of<std::exception>([&] {
               bcpo::configure_context_space(env->info().context_space, *gap.find("context"));
             }),
             Contains("must be adjacent"));
}

TEST_CASE("mixture: the engine feature reaches the oracle's z") {
  const auto env = make_env(kProbes);
  bcpo::ConfigNode root = bcpo::parse_yaml("encoder: {name: oracle}\n", "o.yaml");
  const bcpo::ContextSpace& space = env->info().context_space;
  bcpo::EncoderArgs args;
  args.context_space = space;
  args.observation_dim = 3;
  args.action_dim = 1;
  const auto oracle = registry().make_encoder(*root.find("encoder"), args);
  REQUIRE(oracle->latent_dim() == 2);  // gain and engine
  // As the trainer and ContextualPolicy hand it the episode's context: normalized.
  Eigen::MatrixXf contexts(2, 3), mean, log_std;
  for (int engine = 0; engine < 3; ++engine)
    space.normalize_into(with_engine(bcpo::Context{{1.25}}, engine), contexts.col(engine).data());
  oracle->encode(bcpo::WindowBatch{}, contexts, mean, log_std);
  REQUIRE(mean.rows() == 2);
  for (int engine = 0; engine < 3; ++engine) {
    CHECK(mean(0, engine) == Approx(0.0));  // gain 1.25: the middle of [0.5, 2.0]
    CHECK(mean(1, engine) == Approx(engine - 1.0));
  }
}

TEST_CASE("mixture: backends that cannot share a policy are refused at config time") {
  // Another observation size: named, with both sizes and where.
  const std::string obs = message_of_env(
      "env:\n  backend: mixture\n  backends: [probe_a, probe_b]\n"
      "  options: {probe_b: {obs_dim: 5}}\n");
  CHECK_THAT(obs, Contains("mixture.yaml:3") && Contains("backend 'probe_b' cannot join") &&
                      Contains("observation has 5 values, probe_a's 3 values"));
  CHECK_THAT(message_of_env("env:\n  backend: mixture\n  backends: [probe_a, probe_b]\n"
                            "  options: {probe_b: {task: other}}\n"),
             Contains("simulates task 'other', not 'point'"));
  CHECK_THAT(message_of_env("env: {backend: mixture, backends: [probe_a, probe_a]}"),
             Contains("'probe_a' is listed twice"));
  CHECK_THAT(message_of_env("env: {backend: mixture, backends: [probe_a, mixture]}"),
             Contains("a mixture cannot contain itself"));
  CHECK_THAT(message_of_env("env: {backend: mixture, backends: [probe_a, probe_b], weights: [1]}"),
             Contains("1 weights for 2 backends"));
  CHECK_THAT(
      message_of_env("env: {backend: mixture, backends: [probe_a, probe_b], weights: [0, 0]}"),
      Contains("positive, finite sum"));
  CHECK_THAT(message_of_env("env: {backend: mixture, backends: [probe_a], options: {probe_d: {}}}"),
             Contains("'probe_d' is not one of the mixture's backends") &&
                 Contains("did you mean 'probe_a'?"));
  // A key handed on is checked by every backend, with its file and line.
  CHECK_THAT(message_of_env("env:\n  backend: mixture\n  backends: [probe_a]\n  max_stepz: 3\n"),
             Contains("mixture.yaml:4") && Contains("unknown key 'env.max_stepz'") &&
                 Contains("did you mean 'max_steps'?"));
  CHECK_THAT(message_of_env("env: {backend: mixture, backends: [probe_a, no_such_engine]}"),
             Contains("no_such_engine"));
  if (have("box2d") && have("mujoco")) {
    CHECK_THAT(message_of_env("env: {backend: mixture, task: ant, backends: [mujoco, box2d]}"),
               Contains("box2d") && Contains("ant"));
  }
}

TEST_CASE("mixture: a train run draws its engines per episode and resumes exactly") {
  const fs::path root = bcpo::test::fresh_temp_dir("mixture", "train");
  // 300 episodes of 20 steps, all of them warm-up (random actions): the draws are the run's.
  const std::string config = (root / "mix.yaml").string();
  fs::create_directories(root);
  {
    std::ofstream out(config);
    out << "name: mixture_probe\n"
        << "plugin_path: [" << BCPO_PROBE_PLUGIN_DIR << "]\n"
        << "env: {backend: mixture, backends: [probe_a, probe_b, probe_c], "
           "weights: [0.5, 0.25, 0.25]}\n"
        << "context: {sampler: uniform, train: {gain: [0.5, 2.0]}, eval: {gain: [0.25, 4.0]}}\n"
        << "encoder: {name: oracle}\n"
        << "agent: {name: sac, actor_hidden: [16, 16], critic_hidden: [16, 16]}\n"
        << "train: {total_steps: 6000, warmup_steps: 6000, eval_every: 3000, eval_episodes: 2,"
           " eval_grid_episodes: 1, checkpoint_every: 400}\n";
  }
  const std::string exe = "'" BCPO_EXE "' ";
  const fs::path whole = root / "whole";
  const auto reference = bcpo::test::run_command(exe + "train '" + config + "' --quiet --out '" +
                                                 whole.string() + "'");
  INFO(reference.output);
  REQUIRE(reference.exit_code == 0);
  const auto rows = bcpo::test::read_csv_rows(whole / "metrics.csv");
  REQUIRE_FALSE(rows.empty());
  const auto& header = rows.front();
  const auto column = std::find(header.begin(), header.end(), "context_engine") - header.begin();
  REQUIRE(static_cast<std::size_t>(column) < header.size());
  std::map<std::string, int> counts;
  const int episodes = static_cast<int>(rows.size()) - 1;
  for (std::size_t r = 1; r < rows.size(); ++r)
    ++counts[rows[r].at(static_cast<std::size_t>(column))];
  CHECK(episodes == 300);
  const double p[] = {0.5, 0.25, 0.25};
  for (int e = 0; e < 3; ++e) {
    const int n = counts[std::to_string(e)];
    INFO("engine " << e << ": " << n << " of 300 episodes");
    CHECK(std::abs(n - 300 * p[e]) < 4 * std::sqrt(300 * p[e] * (1 - p[e])));
  }
  // eval.csv names the engine of each point.
  const std::string eval = bcpo::test::read_file(whole / "eval.csv");
  CHECK_THAT(eval, Contains("\nprobe_a,") && Contains("\nprobe_b,") && Contains("\nprobe_c,"));

  // Interrupted by SIGTERM at its first checkpoint and resumed: the same run as one left alone.
  const std::string learning = " train.total_steps=4000 train.warmup_steps=1000";
  const fs::path twin = root / "twin", cut = root / "cut";
  REQUIRE(bcpo::test::run_command(exe + "train '" + config + "'" + learning + " --quiet --out '" +
                                  twin.string() + "'")
              .exit_code == 0);
  fs::create_directories(cut);
  const pid_t pid = bcpo::test::start_background(
      exe + "train '" + config + "'" + learning + " --quiet --out '" + cut.string() + "'",
      cut / "log.txt");
  REQUIRE(bcpo::test::wait_for_file(cut / "checkpoint.bcpo", pid));
  ::kill(pid, SIGTERM);
  INFO(bcpo::test::read_file(cut / "log.txt"));
  REQUIRE(bcpo::test::wait_exit(pid) == 128 + SIGTERM);
  const auto resumed =
      bcpo::test::run_command(exe + "train --resume '" + cut.string() + "' --quiet");
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  CHECK(bcpo::test::read_file(twin / "model" / "agent.state") ==
        bcpo::test::read_file(cut / "model" / "agent.state"));
  CHECK(bcpo::test::metrics_without_timing(twin / "metrics.csv") ==
        bcpo::test::metrics_without_timing(cut / "metrics.csv"));
  CHECK(bcpo::test::read_file(twin / "eval.csv") == bcpo::test::read_file(cut / "eval.csv"));
}

TEST_CASE("resume finds plugins of a relative plugin_path (the run folder keeps it absolute)") {
  // The probes live only in a folder the config names relative to itself.
  const fs::path root = bcpo::test::fresh_temp_dir("mixture", "relative");
  fs::create_directories(root / "conf" / "myplugins");
  fs::copy_file(fs::path(BCPO_PROBE_PLUGIN_DIR) / "bcpo_mixture_probe.so",
                root / "conf" / "myplugins" / "bcpo_mixture_probe.so");
  const fs::path config = root / "conf" / "run.yaml";
  std::ofstream(config) << "name: relative\nplugin_path: [myplugins]\n"
                        << "env: {backend: probe_a}\n"
                        << "context: {train: {gain: [0.5, 2.0]}}\n"
                        << "agent: {name: sac, actor_hidden: [16], critic_hidden: [16]}\n"
                        << "train: {total_steps: 600, warmup_steps: 300, eval_every: 300,"
                           " eval_episodes: 1, eval_grid_episodes: 1}\n";
  const std::string exe = "'" BCPO_EXE "' ";
  const fs::path run = root / "run";
  // Started from elsewhere than the config's folder, so only the config's own folder can
  // resolve the relative entry.
  const auto first = bcpo::test::run_command("cd / && " + exe + "train '" + config.string() +
                                             "' --quiet --out '" + run.string() + "'");
  INFO(first.output);
  REQUIRE(first.exit_code == 0);
  CHECK_THAT(bcpo::test::read_file(run / "config.yaml"),
             Contains((root / "conf" / "myplugins").string()));
  const auto resumed = bcpo::test::run_command("cd / && " + exe + "train --resume '" +
                                               run.string() + "' train.total_steps=900 --quiet");
  INFO(resumed.output);
  CHECK(resumed.exit_code == 0);
  CHECK_THAT(bcpo::test::read_file(run / "summary.json"), Contains("\"total_steps\": 900"));
}
