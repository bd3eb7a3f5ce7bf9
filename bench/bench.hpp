#pragma once
// Benchmarks behind `bcpo bench ...`. Each returns named figures that the command prints as
// `key: value` lines (or JSON). Timings are medians over repeats: the machine is shared.
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace bcpo::bench {

using Figures = std::vector<std::pair<std::string, double>>;

// Runs `body` `iterations` times per repeat and returns the median seconds per iteration.
double median_seconds_per_iteration(const std::function<void()>& body, int iterations, int repeats);

struct MlpBenchOptions {
  int input_dim = 256;
  std::vector<int> hidden{256, 256};
  int output_dim = 256;
  int batch = 128;
  int iterations = 200;
  int repeats = 7;
};

// Forward + backward + Adam step of an MLP (on the layers' kernel), against plain Eigen GEMMs of
// the same shapes (W x, g x^T and W^T g for every layer) in the same process, both on one thread.
Figures mlp_bench(const MlpBenchOptions& options);

struct GemmBenchOptions {
  int rows = 256;   // a layer's outputs
  int depth = 256;  // its inputs
  int cols = 128;   // the batch
  int iterations = 200;
  int repeats = 7;
};

// The three products of a dense layer (y = W x, dW += g x^T, dx = W^T g) on the layers' own
// kernel and as plain Eigen products, side by side in GFLOP/s.
Figures gemm_bench(const GemmBenchOptions& options);

struct CoresBenchOptions {
  int kilobytes = 256;             // the buffer moved between the cores (an actor's hidden weights)
  double piece_microseconds = 20;  // the first piece of the timed pool runs
  int repeats = 51;
};

// Two threads and one buffer: passes that read or write it after the other thread did nothing,
// read it or wrote it (GB/s); and what a WorkerPool split costs by itself (microseconds).
Figures cores_bench(const CoresBenchOptions& options);

}  // namespace bcpo::bench

namespace bcpo {
class Registry;
}

namespace bcpo::bench {

struct AgentBenchOptions {
  std::string agent = "sac";
  int observation_dim = 17;
  int action_dim = 6;
  int latent_dim = 0;
  std::vector<int> hidden{256, 256};  // the actor's and both critics' hidden widths
  int batch = 128;
  int updates = 3000;
  int repeats = 5;
  int threads = 1;
  bool flush_denormals = true;  // as train.flush_denormals
  std::int64_t buffer_transitions = 100000;
};

// Full agent updates (critics, actor, targets, entropy weight) on minibatches sampled from a
// replay buffer filled with random transitions; the agent comes from its plugin with its
// default config, the networks' hidden widths set to `hidden`.
Figures agent_bench(const AgentBenchOptions& options, const Registry& registry);

}  // namespace bcpo::bench
