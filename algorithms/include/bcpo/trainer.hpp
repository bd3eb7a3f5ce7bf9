#pragma once
// The training loop of every method: BCPO (window encoders kl, infonce), its baselines (dr, oracle)
// and a plain agent (no encoder) run through the same steps; what differs is the encoder.
//
//  1. Warm-up: uniform random actions until `warmup_steps` steps and `warmup_episodes` complete
//     episodes are in the buffer; then `encoder_pretrain_steps` encoder updates (trainable
//     encoders only) at beta_start.
//  2. Each iteration is one episode: the context from the ContextSampler; the agent acts on
//     [s, z], z from ContextualPolicy (the partial window while t < k, then O_k; a sample of q
//     with one eps per episode when `latent: sample`, its mean otherwise); after warm-up,
//     `updates_per_step` (N_rl) agent updates per environment step on uniform minibatches.
//  3. After each episode (after warm-up): `encoder_updates` (N_enc) encoder updates on windows of
//     the newest `recent_episodes` (M) episodes, importance weights (sampler density now over the
//     density at collection) clipped to [1 - importance_clip, 1 + importance_clip], beta annealed
//     linearly from beta_start to beta_end over `beta_anneal_steps` steps after warm-up. With
//     `encoder_updates_per_steps` T > 0: N_enc per T environment steps instead, each episode
//     getting its share by its length (the remainder carried to the next episode). The encoder's
//     side of the loop lives in EncoderSchedule (encoder_schedule.hpp).
//  4. z of a minibatch is recomputed with the current encoder, never stored: the encodings
//     (mu, log sigma) of stored windows are cached per episode with the encoder's version and
//     recomputed only when the encoder changed since (or the episode's window grew):
//     LatentCache (latent_cache.hpp).
//  5. Diagnostics per episode in metrics.csv (MetricsLog, metrics_log.hpp): beta, window k, L_IB,
//     KL, the I(C;Z) estimate over the context bins (context_bins.hpp), with
//     `mi_heldout_every` also the estimate on held-out episodes, and the Fano bound
//     (1 - delta) log N - log 2. When the checked estimate stays below the bound for
//     `window_patience` episodes a warning is logged and, with `encoder.auto_window: true`, the
//     encoder is rebuilt with a doubled window and pretrained.
//
// Evaluations every `eval_every` steps on `eval_episodes` contexts drawn once from the training
// distribution (deterministic policy, z = the encoder mean); at the end, also over the context
// grid `eval_grid` (in_dist_return and ood_return in summary.json, eval.csv). With
// `final_policy: best` the run's result (the final and grid evaluations, model/) is the policy of
// its best evaluation instead of its last (the latest among equals, the last one unless another
// scored strictly more): the agent's and encoder's states are kept in memory (and in checkpoints)
// at each evaluation that matches the best so far. A window growth restarts the choice: a policy
// of the smaller window does not fit the rebuilt encoder. The checkpoint at the end holds the
// last state, so that an extended run trains on from where this one stopped.
//
// Output, in the run folder: config.yaml (the resolved config), metrics.csv (a row per training
// episode), summary.json (totals and the final evaluation), model/ (run_model.hpp), eval.csv;
// with `snapshot_every`, snapshots/step_<S>/ (model/'s files) at each multiple S of it; with
// `tensorboard`, tb/ (TensorBoard event files, tensorboard_log.hpp).
#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/encoder_schedule.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/metrics_log.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/run_folder.hpp"
#include "bcpo/tensorboard_log.hpp"
#include "bcpo/train_options.hpp"
#include "bcpo/train_progress.hpp"

namespace bcpo {

struct EvalResult {
  std::int64_t step = 0;
  std::vector<double> returns;
  double mean() const;
};

struct TrainSummary {
  std::int64_t total_steps = 0;
  std::int64_t episodes = 0;
  std::int64_t updates = 0;
  std::int64_t encoder_updates = 0;
  std::int64_t warmup_end_step = 0;
  int encoder_window = 0;
  double wall_seconds = 0;
  double in_dist_return = 0;  // NaN when the grid evaluation is off or has no such point
  double ood_return = 0;
  bool interrupted = false;             // stopped by the stop flag, after a checkpoint
  std::int64_t resumed_from_step = -1;  // -1 when the run started fresh
  std::vector<EvalResult> evaluations;  // the last one is the last policy's evaluation
  // The evaluation of the policy the run gives (train.final_policy), on the evaluations'
  // contexts and resets; its `step` is the step that policy was trained to.
  EvalResult final_evaluation;
  GridSummary grid;  // the final grid evaluation (empty when off)
  // Wall seconds in each part of the run (kTrainPhaseNames order), summing to wall_seconds up
  // to the setup before the loop: where the time goes, per run, without a profiler.
  std::array<double, 6> phase_seconds{};
};

// summary.json's names of TrainSummary::phase_seconds: acting and the environment's steps
// (with the replay insertions and the per-episode bookkeeping), the agent's updates (sampling
// included), the encoder's updates (pretraining included), the periodic evaluations, the final
// grid evaluation, and checkpoints, snapshots and the model.
inline constexpr std::array<const char*, 6> kTrainPhaseNames{
    "collecting", "agent_update", "encoder_update", "evaluation", "grid_evaluation", "saving"};

class Trainer {
 public:
  // `log` receives progress lines (nullptr: quiet). `registry` (may be null) is needed only to
  // rebuild the encoder with `encoder.auto_window`.
  Trainer(ConfigNode resolved, RunComponents run, std::filesystem::path run_dir,
          std::function<void(const std::string&)> log, const Registry* registry = nullptr);
  TrainSummary run();

  // Restores the state of `checkpoint` (a file written by this trainer) before run(), which then
  // continues where the checkpointed run was. Throws bcpo::Error naming the file and the reason
  // (corrupted, truncated, another config or other shapes) before anything is changed on disk.
  void resume(const std::filesystem::path& checkpoint);
  // run() checks this flag at every step; once it is set, the run finishes its episode, writes a
  // checkpoint and returns with TrainSummary::interrupted.
  void set_stop_flag(const std::atomic<int>* flag) { stop_ = flag; }
  // Calls `report` every `interval_seconds` of training (and once at the end); without it the
  // progress goes to `log` every train.log_every_seconds as a plain line.
  void set_progress(std::function<void(const TrainProgress&)> report, double interval_seconds);

  // The beta of the encoder updates at environment step `step`.
  double beta_at(std::int64_t step) const { return encoder_.beta_at(step); }

 private:
  // What the run is doing, so that an allocation that fails says which keys sized it.
  enum class Phase {
    collecting,
    agent_update,
    encoder_update,
    evaluation,
    grid_evaluation,
    saving
  };
  TrainSummary run_loop();
  std::string out_of_memory_message(Phase phase) const;
  // Ends the current phase (its time into summary_.phase_seconds) and starts `next`.
  void enter_phase(Phase next);
  double elapsed_seconds() const;

  bool in_warmup() const;
  void start_episode();
  // The sampler's next context, checked against its contract (valid, inside the train ranges,
  // a finite density, stored in `density` if given): a breach is an error naming the sampler,
  // not a later one naming the env.
  Context sample_context(Rng& rng, double* density = nullptr);
  void collect_step();
  void end_warmup();
  void update_agent();
  void finish_episode();
  // The encoder was rebuilt with a longer window: new policies over it, no kept policy.
  void after_window_growth();
  std::shared_ptr<Encoder> rebuild_encoder(int window);
  void make_policies();
  void warn(const std::string& message);
  EvalResult evaluate();
  void evaluate_grid_at_end();
  void stop_interrupted();

  struct KeptPolicy;
  // The agent's and encoder's states now, as evaluated at `result`.
  KeptPolicy current_policy(const EvalResult& result) const;
  void load_policy(const KeptPolicy& policy, const std::string& what);
  // Keeps the current policy as the best one when `result` matches or beats the best so far.
  void consider_for_final_policy(const EvalResult& result);
  // After the last policy's evaluation: sets summary_.final_evaluation and, when an earlier
  // policy scored more (final_policy: best), loads it and returns the last one to put back.
  std::optional<KeptPolicy> settle_final_policy();

  void write_metrics_row();
  void flush_metrics(bool final);
  void write_summary() const;
  void report_progress(double now);
  void write_checkpoint();
  void maybe_checkpoint();

  ConfigNode config_;
  RunComponents run_;  // its encoder is the schedule's (encoder_.encoder())
  std::filesystem::path dir_;
  std::function<void(const std::string&)> log_;
  const Registry* registry_;
  TrainOptions options_;
  std::uint64_t seed_ = 0;
  ReplayBuffer buffer_;
  Rng env_rng_, action_rng_, replay_rng_, update_rng_, context_rng_;
  int obs_dim_, act_dim_;
  EncoderSchedule encoder_;
  std::vector<Context> eval_contexts_;
  std::uint64_t eval_seed_ = 0;
  std::unique_ptr<ContextualPolicy> policy_, eval_policy_;

  // The episode being collected.
  Context context_;
  Eigen::VectorXf observation_;
  StepResult result_;
  std::vector<float> action_;
  double episode_return_ = 0;
  double last_return_ = std::numeric_limits<double>::quiet_NaN();  // of the last full episode
  int episode_length_ = 0;
  bool episode_open_ = false;

  std::int64_t step_ = 0;
  std::int64_t episodes_ = 0;
  bool learning_ = false;  // warm-up is over
  ReplaySample sample_;
  // The agent's last update: its metric names (known after the first) and values.
  std::vector<std::string> metric_names_;
  std::vector<std::pair<std::string, double>> last_metrics_;
  TrainSummary summary_;
  std::vector<std::string> warnings_;  // summary.json's, each once

  Phase phase_ = Phase::collecting;
  std::chrono::steady_clock::time_point phase_start_ = std::chrono::steady_clock::now();

  // final_policy: best. step -1: none kept yet (or the window grew since).
  struct KeptPolicy {
    std::int64_t step = -1;
    double mean_return = 0;      // of its evaluation
    std::string agent, encoder;  // their save() bytes (encoder: empty without one)
  };
  KeptPolicy best_policy_;

  MetricsLog metrics_;
  std::optional<MetricsHeader> metrics_header_;  // once the metric names are known
  TensorBoardLog tensorboard_;                   // fed by metrics_ as its rows are written
  ProgressReporter progress_;
  // Checkpoints: at the first episode end at or after each multiple of checkpoint_every, at a
  // stop request and at the end (checkpoint.bcpo in the run folder).
  std::int64_t next_checkpoint_ = 0;
  const std::atomic<int>* stop_ = nullptr;
  bool resumed_ = false;
  double elapsed_offset_ = 0;  // wall seconds of the run before it was resumed
  std::chrono::steady_clock::time_point start_;
};

}  // namespace bcpo
