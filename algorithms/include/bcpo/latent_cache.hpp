#pragma once
// z of the agent's minibatches, recomputed with the current encoder and never stored in the
// replay buffer (seed, section 7): the encoder is fixed between two inner loops, so the encodings
// (mu, log sigma) of each stored window are computed once per encoder version and reused by every
// batch until the encoder changes (or the episode's window grows); fresh noise per batch when z
// is sampled. The same numbers as re-encoding every batch, at a fraction of the cost.
#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Core>

#include "bcpo/batch.hpp"
#include "bcpo/context.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

class LatentCache {
 public:
  LatentCache(int observation_dim, int action_dim, int latent_dim);

  // A slot for a new episode of the buffer (ids arrive in order).
  void add_episode(std::int64_t id);
  // z of every sample of `sample` into `latents` (latent_dim x B): the stale entries of this batch
  // encoded in one call with `encoder` (window k from step `window_start`, at `version`), then mu
  // (+ sigma * eps when `sample_latent`, eps from `rng`) read from the cache. Entries of evicted
  // episodes are dropped.
  void fill(const ReplaySample& sample, const ReplayBuffer& buffer, Encoder& encoder, int window,
            int window_start, std::int64_t version, const ContextSpace& space, bool sample_latent,
            Rng& rng, Eigen::MatrixXf& latents);

  // Saved in checkpoints, so that a resumed run uses the very numbers the uninterrupted one does.
  void save(nn::ArchiveWriter& out) const;
  // Reads the entries whole (their latent size checked) before it replaces its own.
  void load(const nn::ArchiveReader& in);

 private:
  struct Entry {
    std::int64_t version = -1;  // encoder version of the entry; -1: never encoded
    int steps = 0;              // window steps it encoded
    Eigen::VectorXf mean, log_std;
  };
  Entry& entry(std::int64_t id) { return entries_[static_cast<std::size_t>(id - first_id_)]; }

  int observation_dim_, action_dim_, latent_dim_;
  std::deque<Entry> entries_;  // entries_[id - first_id_]
  std::int64_t first_id_ = 0;
  // The stale entries of one batch, encoded together.
  std::vector<std::int64_t> stale_ids_;
  WindowBatch stale_windows_;
  Eigen::MatrixXf stale_contexts_, stale_mean_, stale_log_std_;
};

}  // namespace bcpo
