#pragma once
// The replay buffer of the off-policy loop. It keeps whole episodes: their transitions
// (s, a, r, s', terminated), the context label each was collected under and the sampler's
// density of it at collection time (for importance weights), so that encoders can read each
// episode's first k steps and trainers can recompute z with the current encoder. It never
// stores z.
//
// Capacity counts transitions; when full, whole episodes are evicted oldest first (never the
// episode being collected). Sampling is uniform over the stored transitions and also returns
// each transition's episode and step, so the trainer can attach the episode's latent.
// Truncation at a time limit is not termination: a truncated last step is stored with
// terminated = 0, so its target still bootstraps from s'.
#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "bcpo/batch.hpp"
#include "bcpo/context.hpp"
#include "bcpo/export.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

struct ReplaySample {
  TransitionBatch batch;                  // latents left empty: the trainer fills them
  std::vector<std::int64_t> episode_ids;  // B
  std::vector<int> steps;                 // B, step index within its episode
};

class BCPO_API ReplayBuffer {
 public:
  ReplayBuffer(int observation_dim, int action_dim, std::int64_t capacity);

  // Starts an episode collected under `context` (raw feature values) where the sampler's
  // density was `sampler_probability`. Returns its id (ids increase from 0, never reused).
  std::int64_t begin_episode(const Context& context, double sampler_probability);
  void add(std::span<const float> observation, std::span<const float> action, double reward,
           std::span<const float> next_observation, bool terminated);
  // Ends the episode being collected (it stays sampleable, as it was while being collected).
  void end_episode();

  std::int64_t size() const { return stored_; }  // transitions
  std::int64_t capacity() const { return capacity_; }
  std::size_t episode_count() const { return episodes_.size(); }
  int observation_dim() const { return observation_dim_; }
  int action_dim() const { return action_dim_; }

  // Uniform transitions; throws bcpo::Error when the buffer holds fewer than `batch_size`.
  void sample(int batch_size, Rng& rng, ReplaySample& out) const;

  struct EpisodeInfo {
    std::int64_t id;
    int length;
    bool complete;
    Context context;
    double sampler_probability;
  };
  // The i-th stored episode, oldest first (0 <= i < episode_count()).
  EpisodeInfo episode(std::size_t index) const;
  // The context label of a stored episode, without copying it (for per-batch use).
  const Context& context_of(std::int64_t episode_id) const { return find(episode_id).context; }
  int length_of(std::int64_t episode_id) const { return find(episode_id).length; }
  double sampler_probability_of(std::int64_t episode_id) const {
    return find(episode_id).sampler_probability;
  }
  // Id of the i-th stored episode, oldest first, without copying its context.
  std::int64_t episode_id(std::size_t index) const { return episodes_.at(index).id; }
  // Index (for episode()) of the episode with this id; throws if it was evicted.
  std::size_t index_of(std::int64_t episode_id) const;

  // Writes min(k, steps, length - first) steps of the episode with this id, starting at step
  // `first`, as (s, a, s') into column `column` of `out` (sized k * (2 obs + act) x B by the
  // caller), with the mask. first = 0 is the window O_k the encoders read; a later `first`
  // gives another window of the same episode (contrastive positives).
  void fill_window(std::int64_t episode_id, int k, int steps, WindowBatch& out, Eigen::Index column,
                   int first = 0) const;
  // One transition of an episode (obs, action, next obs) into a column of each matrix.
  void fill_transition(std::int64_t episode_id, int step, Eigen::MatrixXf& observations,
                       Eigen::MatrixXf& actions, Eigen::MatrixXf& next_observations,
                       Eigen::Index column) const;

  void save(nn::ArchiveWriter& out, const std::string& prefix) const;
  void load(const nn::ArchiveReader& in, const std::string& prefix);

 private:
  struct Episode {
    std::int64_t id;
    std::int64_t first;  // absolute index of its first transition
    int length = 0;
    bool complete = false;
    Context context;
    double sampler_probability = 0.0;
    Eigen::MatrixXf observations, actions, next_observations;  // one column per step
    std::vector<float> rewards;
    std::vector<std::uint8_t> terminated;
  };
  const Episode& find(std::int64_t id) const;
  void evict_for_one();

  int observation_dim_;
  int action_dim_;
  std::int64_t capacity_;
  std::int64_t stored_ = 0;
  std::int64_t next_index_ = 0;  // absolute index of the next transition
  std::int64_t next_id_ = 0;
  std::deque<Episode> episodes_;
  // episodes_[i].first, contiguous: sample()'s binary search, once per transition drawn, stays
  // in a few cache lines instead of hopping across the deque's blocks (with the raw column
  // copies: a batch of 100 from 100 episodes in 7.5 us instead of 8.4, `bcpo bench sac`'s
  // sampling_milliseconds).
  std::vector<std::int64_t> firsts_;
};

}  // namespace bcpo
