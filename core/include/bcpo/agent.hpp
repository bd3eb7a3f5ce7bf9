#pragma once
// The off-policy agent interface (SAC, TD3, ...). The agent acts on the augmented state [s, z]:
// the observation and the latent summary of the episode's context from the encoder (z may be
// empty: domain randomization).
//
// Contract:
//  - act() writes an action inside the action space; deterministic=true gives the policy's mode
//    (evaluation), false samples for exploration using the given Rng (the agent keeps no hidden
//    randomness, so a run is reproducible from its seed).
//  - update() performs one gradient update on the batch (critics, actor, targets, entropy weight
//    as the algorithm prescribes) and returns its diagnostics; it throws bcpo::Error naming the
//    loss and the update count when a loss becomes NaN or infinite.
//  - save() writes every parameter and optimizer state; load() restores them exactly and throws
//    bcpo::Error (changing nothing) when the stream holds other shapes or is corrupted.
#include <cstdint>
#include <iosfwd>
#include <span>
#include "bcpo/export.hpp"

#include "bcpo/batch.hpp"
#include "bcpo/metrics.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/spaces.hpp"

namespace bcpo {

// What an agent factory is told about the problem besides its own config section.
struct AgentArgs {
  int observation_dim = 0;
  int latent_dim = 0;
  BoxSpace action_space;
  std::uint64_t seed = 0;  // initial parameters only, via Rng::derive(seed, "<plugin>-...")
  // Threads an update may use (train.threads: 1 or 2). An agent that uses more than one must
  // give bit-identical results for every count (bcpo/parallel.hpp says how). update() runs in
  // the trainer's floating-point mode (train.flush_denormals); WorkerPool passes it on, threads
  // of the agent's own must take it too (bcpo/float_mode.hpp: set_float_mode(float_mode())).
  int threads = 1;
  // The updates the run plans ((train.total_steps - train.warmup_steps) x
  // train.updates_per_step), the horizon of a learning-rate schedule; 0 when the caller does not
  // know (a benchmark, a test).
  std::int64_t planned_updates = 0;
};

class BCPO_API Agent {
 public:
  virtual ~Agent() = default;

  virtual void act(std::span<const float> observation, std::span<const float> latent,
                   bool deterministic, Rng& rng, std::span<float> action) = 0;
  virtual MetricsView update(const TransitionBatch& batch, Rng& rng) = 0;
  virtual std::int64_t update_count() const = 0;

  virtual void save(std::ostream& out) const = 0;
  virtual void load(std::istream& in) = 0;
};

}  // namespace bcpo
