#pragma once
// The encoder's half of the BCPO dual loop (seed, section 3), and everything it keeps:
//
//  - pretraining at the end of the warm-up: `encoder_pretrain_steps` updates at beta_start;
//  - the inner loop after each episode: N_enc updates (`encoder_updates`; with
//    `encoder_updates_per_steps` T > 0, N_enc per T environment steps, each episode getting its
//    share by its length) on windows of the newest `recent_episodes` (M) episodes, with
//    importance weights (the sampler's density now over its density at collection) clipped to
//    [1 - importance_clip, 1 + importance_clip];
//  - beta annealed linearly from beta_start to beta_end over `beta_anneal_steps` after warm-up;
//  - the sufficiency check: the I(C;Z) estimate over the context bins against their Fano bound;
//    below it for `window_patience` episodes, a warning and, with `encoder.auto_window`, the
//    encoder rebuilt with a doubled window and pretrained again;
//  - with `mi_heldout_every` n, one episode in n held out of every encoder batch, and I(C;Z)
//    estimated on their windows after each inner loop (HeldOutMiEstimator), the estimate the
//    sufficiency check reads with `sufficiency_estimate: heldout`;
//  - z of the agent's minibatches (LatentCache for window encoders, the context for the oracle).
//
// The trainer tells it when learning starts and when an episode ends, and asks it for z. Every
// encoder (dr, oracle, none) goes through it; only trainable ones update.
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bcpo/context_bins.hpp"
#include "bcpo/contextual_policy.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/latent_cache.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/sufficiency_estimate.hpp"
#include "bcpo/train_options.hpp"

namespace bcpo {

class EncoderSchedule {
 public:
  using Report = std::function<void(const std::string&)>;
  // Makes the encoder again with a window of k steps (auto_window); the run's config records it.
  using RebuildEncoder = std::function<std::shared_ptr<Encoder>(int window)>;

  struct Setup {
    int observation_dim = 0, action_dim = 0;
    std::uint64_t seed = 0;
    std::string encoder_name;  // for messages
    bool auto_window = false;  // encoder.auto_window
    int max_window = 0;        // encoder.max_window
    int window_start = 0;      // encoder.window_start: O_k is steps window_start ..
    RebuildEncoder rebuild;    // needed with auto_window
    Report log;                // progress lines (may be empty)
    Report warn;               // warnings for summary.json (recorded once each)
  };

  // `encoder` may be null (no encoder section). The space, sampler and buffer are the trainer's
  // and outlive this object.
  EncoderSchedule(const TrainOptions& options, std::shared_ptr<Encoder> encoder,
                  const ContextSpace& space, const ContextSampler& sampler,
                  const ReplayBuffer& buffer, Setup setup);

  Encoder* encoder() const { return encoder_.get(); }
  int latent_dim() const { return latent_dim_; }
  int window() const { return window_; }
  bool trainable() const { return trainable_; }
  std::int64_t updates() const { return updates_; }

  // The beta of the encoder updates at environment step `step`.
  double beta_at(std::int64_t step) const;

  // A new episode `id` of the buffer starts at `context`: its cache slot, and the policy's
  // begin() with the latents' stream.
  void begin_episode(std::int64_t id, const Context& context, bool sample_latent,
                     ContextualPolicy& policy);
  // The warm-up ended at `step`: beta's annealing starts, trainable encoders are pretrained.
  void start_learning(std::int64_t step);
  // After a finished episode of `length` steps at `step` (learning only): the inner loop, the
  // sufficiency check and the window's growth. True when the encoder was rebuilt (the trainer's
  // policies must be made again, and a kept policy no longer fits).
  bool after_episode(int length, std::int64_t step);
  // z of the minibatch `sample` into its batch.latents.
  void fill_latents(ReplaySample& sample, const ReplayBuffer& buffer, bool sample_latent);

  // Diagnostics: the last inner loop's averages (NaN: not reported), the bound, the bins.
  double beta() const { return beta_; }
  double mi_estimate() const { return mi_estimate_; }
  // The held-out estimate of the last inner loop (NaN: none held out, or none yet).
  double mi_heldout() const { return heldout_.mi; }
  // The estimate the sufficiency check reads.
  double checked_estimate() const {
    return options_.sufficiency_heldout ? heldout_.mi : mi_estimate_;
  }
  // Whether the episode of buffer id `id` is held out of the encoder's batches.
  bool held_out(std::int64_t id) const {
    return options_.mi_heldout_every > 0 && (id + heldout_offset_) % options_.mi_heldout_every == 0;
  }
  double fano_bound() const { return fano_bound_; }
  int num_bins() const { return bins_.count(); }
  // Whether metrics.csv has encoder columns once the first update ran.
  bool expects_updates() const;
  // metrics.csv's encoder columns (empty before the first update) and this row's values.
  std::vector<std::string> column_names() const;
  std::vector<std::string> row_cells() const;

  // Its part of the trainer's checkpoint. load() checks the encoder's state and the cache
  // before it changes anything of its own; `file` names the checkpoint in errors.
  void save(nn::ArchiveWriter& out) const;
  void load(const nn::ArchiveReader& in, const std::string& file);

 private:
  int updates_after_episode(int length);
  void pretrain(std::int64_t updates);
  void update(int updates, double beta);
  void check_update(const EncoderUpdate& result);
  void check_sufficiency(std::int64_t step);
  void grow_window(std::int64_t step);
  void collect_recent_episodes();
  void build_batch();
  void estimate_heldout();

  const TrainOptions& options_;
  std::shared_ptr<Encoder> encoder_;
  const ContextSpace& space_;
  const ContextSampler& sampler_;
  const ReplayBuffer& buffer_;
  Setup setup_;
  int latent_dim_ = 0, window_ = 0;
  bool trainable_ = false;
  Rng encoder_rng_, latent_rng_;

  ContextBins bins_;
  double fano_bound_ = 0;
  std::int64_t learning_start_ = 0;
  std::int64_t updates_ = 0;
  std::int64_t version_ = 0;  // bumped by every inner loop: cached encodings are stale
  // encoder_updates_per_steps: N_enc x steps not yet turned into updates (below T).
  std::int64_t update_credit_ = 0;
  LatentCache cache_;
  // Window-free encoders (oracle): z from the normalized contexts.
  Eigen::MatrixXf context_matrix_, latent_log_std_;
  WindowBatch no_windows_;

  // The newest M episodes of the current inner loop (collect_recent_episodes).
  struct RecentEpisode {
    std::int64_t id;
    int length;
    int bin;       // context bin of the I(C; Z) estimate
    float weight;  // clipped importance weight
  };
  std::vector<RecentEpisode> recent_;
  Eigen::MatrixXf recent_contexts_;  // normalized, a column per recent episode
  EncoderBatch batch_;

  // The held-out estimate: the first of every mi_heldout_every ids, from a seeded offset.
  std::int64_t heldout_offset_ = 0;
  HeldOutMiEstimator heldout_estimator_;
  SufficiencyEstimate heldout_{std::numeric_limits<double>::quiet_NaN()};
  WindowBatch estimate_windows_;
  Eigen::MatrixXf estimate_contexts_, train_means_, heldout_means_, estimate_means_,
      estimate_log_std_;
  Eigen::VectorXi train_bins_, heldout_bins_, estimate_bins_;
  std::vector<std::int64_t> heldout_ids_;  // reused by every estimate

  // The last inner loop, averaged (EncoderUpdate's typed fields; NaN: not reported).
  std::vector<std::string> metric_names_;
  std::vector<double> metric_sums_, metrics_;
  double beta_ = 0;
  double loss_ = std::numeric_limits<double>::quiet_NaN();
  double rate_ = std::numeric_limits<double>::quiet_NaN();
  double mi_estimate_ = std::numeric_limits<double>::quiet_NaN();
  bool update_checked_ = false;  // check_update() ran in this process
  int below_bound_ = 0;
  bool warned_window_ = false;
};

}  // namespace bcpo
