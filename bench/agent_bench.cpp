#include <algorithm>

#include "bcpo/error.hpp"
#include "bcpo/float_mode.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/replay.hpp"
#include "bench.hpp"

namespace bcpo::bench {

namespace {

// Dense-layer FLOPs of one sample through an MLP [in, hidden..., out], forward.
double forward_flops(int in, const std::vector<int>& hidden, int out, double* first_layer) {
  double flops = 0;
  int width = in;
  for (int h : hidden) {
    flops += 2.0 * width * h;
    width = h;
  }
  flops += 2.0 * width * out;
  *first_layer = 2.0 * in * (hidden.empty() ? out : hidden.front());
  return flops;
}

// FLOPs of one update (actor and critics of o.hidden widths). A backward pass
// costs one forward for the weight gradients plus one for the input gradients, less the first
// layer's input gradient where it is not needed.
double update_flops(const AgentBenchOptions& o) {
  const int in = o.observation_dim + o.latent_dim;
  double a1 = 0, c1 = 0;
  const double actor =
      forward_flops(in, o.hidden, o.agent == "sac" ? 2 * o.action_dim : o.action_dim, &a1);
  const double critic = forward_flops(in + o.action_dim, o.hidden, 1, &c1);
  double per_sample = 0;
  if (o.agent == "sac") {
    // critics: actor(s'), 2 targets, 2 critics forward + backward (weights only)
    per_sample += actor + 2 * critic + 2 * critic + 2 * (2 * critic - c1);
    // actor: actor forward, 2 critics forward, input-only backward of each sample through the
    // smaller critic only (one critic's worth in all), actor backward
    per_sample += actor + 2 * critic + critic + (2 * actor - a1);
  } else {
    // TD3: the same critic update; the actor update (through critic 1 only) every 2nd update.
    per_sample += actor + 2 * critic + 2 * critic + 2 * (2 * critic - c1);
    per_sample += 0.5 * (actor + critic + critic + (2 * actor - a1));
  }
  return per_sample * o.batch;
}

}  // namespace

Figures agent_bench(const AgentBenchOptions& o, const Registry& registry) {
  if (o.batch > o.buffer_transitions)
    throw Error("bench: --batch is larger than the buffer");
  ConfigNode section = ConfigNode::map(Location{"bench", 0, 0});
  const Location here{"bench", 0, 0};
  section.set("name", ConfigNode::scalar(o.agent, here), here);
  for (const char* key : {"actor_hidden", "critic_hidden"}) {
    ConfigNode widths = ConfigNode::sequence(here);
    for (int width : o.hidden)
      widths.push_back(ConfigNode::scalar(std::to_string(width), here));
    section.set(key, std::move(widths), here);
  }
  AgentArgs args{o.observation_dim, o.latent_dim, BoxSpace::uniform_bounds(o.action_dim, -1, 1), 1,
                 o.threads};
  auto agent = registry.make_agent(section, args, "agent");

  Rng rng(7);
  ReplayBuffer buffer(o.observation_dim, o.action_dim, o.buffer_transitions);
  std::vector<float> s(o.observation_dim), a(o.action_dim), s2(o.observation_dim);
  const int episode_length = 1000;
  for (std::int64_t t = 0; t < o.buffer_transitions; ++t) {
    if (t % episode_length == 0) {
      if (t > 0)
        buffer.end_episode();
      buffer.begin_episode(Context{{1.0}}, 1.0);
    }
    for (auto& x : s)
      x = static_cast<float>(rng.normal());
    for (auto& x : a)
      x = static_cast<float>(rng.uniform(-1, 1));
    for (auto& x : s2)
      x = static_cast<float>(rng.normal());
    buffer.add(s, a, rng.normal(), s2, rng.uniform() < 0.01);
  }
  buffer.end_episode();

  ReplaySample sample;
  sample.batch.latents = Eigen::MatrixXf::Zero(o.latent_dim, o.batch);
  const auto one_update = [&] {
    buffer.sample(o.batch, rng, sample);
    const FlushDenormals flush(o.flush_denormals);  // as the trainer does around an update
    agent->update(sample.batch, rng);
  };
  for (int i = 0; i < 20; ++i)
    one_update();  // warm-up: first-call allocations, caches
  const int per_repeat = std::max(1, o.updates / o.repeats);
  const double seconds = median_seconds_per_iteration(one_update, per_repeat, o.repeats);
  // The sampling alone, to show what the update itself costs.
  const double sample_seconds =
      median_seconds_per_iteration([&] { buffer.sample(o.batch, rng, sample); }, per_repeat, 3);
  const double flops = update_flops(o);
  return {{"updates_per_second", 1.0 / seconds},
          {"milliseconds_per_update", seconds * 1e3},
          {"sampling_milliseconds", sample_seconds * 1e3},
          {"gflop_per_update", flops * 1e-9},
          {"gflops", flops / seconds * 1e-9},
          {"batch", static_cast<double>(o.batch)},
          {"threads", static_cast<double>(o.threads)},
          {"flush_denormals", o.flush_denormals ? 1.0 : 0.0},
          {"updates_measured", static_cast<double>(per_repeat * o.repeats)}};
}

}  // namespace bcpo::bench
