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
//     getting its share by its length (the remainder carried to the next episode).
//  4. z of a minibatch is recomputed with the current encoder, never stored: the encodings
//     (mu, log sigma) of stored windows are cached per episode with the encoder's version and
//     recomputed only when the encoder changed since (or the episode's window grew).
//  5. Diagnostics per episode in metrics.csv: beta, window k, L_IB, KL, the I(C;Z) estimate over
//     the context bins and the Fano bound (1 - delta) log N - log 2. When the estimate stays
//     below the bound for `window_patience` episodes a warning is logged and, with
//     `encoder.auto_window: true`, the encoder is rebuilt with a doubled window and pretrained.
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
// with `snapshot_every`, snapshots/step_<S>/ (model/'s files) at each multiple S of it.
#include <array>
#include <atomic>
#include <chrono>
#include <deque>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/contextual_policy.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/run_config.hpp"

namespace bcpo {

struct TrainOptions {
  std::int64_t total_steps = 20000;
  std::int64_t warmup_steps = 1000;
  std::int64_t warmup_episodes = 0;
  int batch_size = 128;
  std::int64_t buffer_capacity = 500000;
  int updates_per_step = 1;
  int threads = 1;              // the agent's (AgentArgs::threads); results do not depend on it
  bool flush_denormals = true;  // during the agent's and the encoder's updates
  std::int64_t eval_every = 5000;
  std::int64_t checkpoint_every = 0;
  std::int64_t snapshot_every = 0;  // model snapshots (run_model.hpp), 0: none
  int eval_episodes = 10;
  bool keep_best_policy = false;  // final_policy: best
  std::string eval_grid = "ood";
  int eval_grid_episodes = 3;
  double log_every_seconds = 10.0;

  // The encoder schedule (trainable encoders only).
  std::int64_t encoder_pretrain_steps = 1000;
  int encoder_updates = 50;
  std::int64_t encoder_updates_per_steps = 0;  // 0: N_enc per episode; T: N_enc per T steps
  int encoder_batch_size = 256;
  int recent_episodes = 100;
  double importance_clip = 0.2;
  double partial_windows = 0.25;
  double beta_start = 1e-4;
  double beta_end = 0.1;
  std::int64_t beta_anneal_steps = 0;  // 0: until the end of the run
  bool sample_latent = true;
  int mi_bins = 8;
  double fano_delta = 0.1;
  int window_patience = 20;

  // Reads the validated `train` section; cross-key problems are ConfigErrors with the key.
  static TrainOptions from_config(const ConfigNode& root);
};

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

// What a progress report carries (rates over the interval since the previous report).
struct TrainProgress {
  std::int64_t step = 0, total_steps = 0, episodes = 0;
  double elapsed_seconds = 0, steps_per_second = 0, updates_per_second = 0, eta_seconds = 0;
  double last_return = 0;  // of the last complete episode (NaN before the first)
  double mi_estimate = 0;  // NaN without a trainable encoder
  double fano_bound = 0;
  double beta = 0;
};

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
  double beta_at(std::int64_t step) const;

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

  bool in_warmup() const;
  void start_episode();
  // The sampler's next context, checked against its contract (valid, inside the train ranges,
  // a finite density, stored in `density` if given): a breach is an error naming the sampler,
  // not a later one naming the env.
  Context sample_context(Rng& rng, double* density = nullptr);
  void collect_step();
  void end_warmup();
  void update_agent();
  void fill_batch_latents();
  void finish_episode();
  // N_enc, or with encoder_updates_per_steps this episode's share (moves the credit).
  int encoder_updates_after_episode();
  void pretrain_encoder(std::int64_t updates);
  void update_encoder(int updates, double beta);
  // The first EncoderUpdate of a process: no I(C;Z) estimate is a warning, an error with
  // auto_window.
  void check_encoder_update(const EncoderUpdate& result);
  void collect_recent_episodes();
  void build_encoder_batch();
  int context_bin(const Context& context) const;
  void check_sufficiency();
  void grow_window();
  EvalResult evaluate();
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
  void flush_rows(bool final);
  void write_summary() const;
  void report_progress(double now);
  void write_checkpoint();
  void maybe_checkpoint();

  struct CachedLatent {
    std::int64_t version = -1;  // encoder version of the entry; -1: never encoded
    int steps = 0;              // window steps it encoded
    Eigen::VectorXf mean, log_std;
  };

  ConfigNode config_;
  RunComponents run_;
  std::filesystem::path dir_;
  std::function<void(const std::string&)> log_;
  const Registry* registry_;
  TrainOptions options_;
  ReplayBuffer buffer_;
  Rng env_rng_, action_rng_, replay_rng_, update_rng_, context_rng_, encoder_rng_, latent_rng_;
  std::vector<Context> eval_contexts_;
  int obs_dim_, act_dim_, latent_dim_ = 0, window_ = 0;
  bool trainable_encoder_ = false;
  std::unique_ptr<ContextualPolicy> policy_, eval_policy_;

  // The episode being collected.
  Context context_;
  Eigen::VectorXf observation_;
  StepResult result_;
  std::vector<float> action_;
  double episode_return_ = 0;
  double last_return_ = std::numeric_limits<double>::quiet_NaN();  // of the last full episode
  int episode_length_ = 0;

  std::int64_t step_ = 0;
  std::int64_t episodes_ = 0;
  bool learning_ = false;  // warm-up is over
  std::int64_t learning_start_ = 0;
  std::vector<std::pair<std::string, double>> last_metrics_;
  ReplaySample sample_;
  TrainSummary summary_;

  // z of minibatches: window-free encoders from the contexts; window encoders from the cache.
  Eigen::MatrixXf context_matrix_, latent_log_std_, eps_;
  WindowBatch no_windows_, stale_windows_;
  Eigen::MatrixXf stale_contexts_, stale_mean_, stale_log_std_;
  std::vector<std::int64_t> stale_ids_;
  std::deque<CachedLatent> cache_;  // cache_[id - cache_first_id_]
  std::int64_t cache_first_id_ = 0;
  std::int64_t encoder_version_ = 0;
  // encoder_updates_per_steps: N_enc x steps not yet turned into updates (below T).
  std::int64_t encoder_update_credit_ = 0;

  // Encoder updates.
  EncoderBatch encoder_batch_;
  // The newest M episodes of the current inner loop (collect_recent_episodes).
  struct RecentEpisode {
    std::int64_t id;
    int length;
    int bin;       // context bin of the I(C; Z) estimate
    float weight;  // clipped importance weight
  };
  std::vector<RecentEpisode> recent_;
  Eigen::MatrixXf recent_contexts_;  // normalized, a column per recent episode
  bool auto_window_ = false;         // encoder.auto_window, read once
  int max_window_ = 0;               // encoder.max_window
  int num_bins_ = 1;
  std::vector<std::size_t> active_features_;
  std::vector<int> bins_of_feature_;  // per active feature
  std::vector<std::string> encoder_metric_names_;
  std::vector<double> encoder_metric_sums_, encoder_metrics_;
  double beta_ = 0;
  // The encoder's last inner loop, averaged (EncoderUpdate's typed fields; NaN: not reported).
  double encoder_loss_ = std::numeric_limits<double>::quiet_NaN();
  double encoder_rate_ = std::numeric_limits<double>::quiet_NaN();
  double mi_estimate_ = std::numeric_limits<double>::quiet_NaN();
  bool encoder_update_checked_ = false;  // check_encoder_update() ran in this process
  double fano_bound_ = 0;
  int below_bound_ = 0;
  bool warned_window_ = false;

  std::vector<std::string> warnings_;
  Phase phase_ = Phase::collecting;
  std::chrono::steady_clock::time_point phase_start_ = std::chrono::steady_clock::now();
  // Ends the current phase (its time into summary_.phase_seconds) and starts `next`.
  void enter_phase(Phase next);

  // final_policy: best. step -1: none kept yet (or the window grew since).
  struct KeptPolicy {
    std::int64_t step = -1;
    double mean_return = 0;      // of its evaluation
    std::string agent, encoder;  // their save() bytes (encoder: empty without one)
  };
  KeptPolicy best_policy_;

  // metrics.csv: rows wait until the metric names are known (the first updates).
  struct MetricsRow {
    std::vector<std::string> base, agent, encoder;
  };
  std::vector<MetricsRow> pending_rows_;
  std::size_t header_encoder_columns_ = 0;
  bool header_written_ = false;
  std::vector<std::string> metric_names_;
  double last_row_time_ = 0;
  std::int64_t last_row_step_ = 0;
  double last_log_time_ = 0;
  // Checkpoints: at the first episode end at or after each multiple of checkpoint_every, at a
  // stop request and at the end (checkpoint.bcpo in the run folder); metrics rows still waiting
  // for their header travel in the checkpoint.
  std::int64_t checkpoint_every_ = 0, next_checkpoint_ = 0;
  const std::atomic<int>* stop_ = nullptr;
  bool episode_open_ = false;
  bool resumed_ = false;
  double elapsed_offset_ = 0;         // wall seconds of the run before it was resumed
  std::uintmax_t metrics_bytes_ = 0;  // metrics.csv size at the checkpoint
  std::uint64_t eval_seed_ = 0;
  std::function<void(const TrainProgress&)> progress_;
  double progress_interval_ = 0;
  std::int64_t progress_step_ = 0, progress_updates_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// Every check `bcpo train` makes of a resolved run before it writes anything, and its train
// options: the cross-key checks of TrainOptions::from_config, and train keys whose allocations
// would not fit in this machine's memory (train.eval_episodes, train.encoder_batch_size at the
// longest window the run may grow to). Throws ConfigError naming the key. `bcpo train`,
// `bcpo config check`, `bcpo grid` and the Trainer run it; an allocation it does not foresee
// fails in Trainer::run with an Error naming the phase and the keys that size it.
TrainOptions validate_run(const ConfigNode& resolved, const RunComponents& run);

// One line: steps, percent, rates, ETA, the last return and the I(C;Z) estimate.
std::string format_progress(const TrainProgress& progress);
std::string format_duration(double seconds);

// The checkpoint file of a run folder.
inline std::filesystem::path checkpoint_path(const std::filesystem::path& run_dir) {
  return run_dir / "checkpoint.bcpo";
}

// runs/<name>/seed<seed> (or `out` when given); refuses a folder that already holds a run (its
// metrics, config, summary or checkpoint, an interrupted one included) unless `overwrite`.
std::filesystem::path prepare_run_dir(const ConfigNode& resolved,
                                      const std::optional<std::filesystem::path>& out,
                                      bool overwrite);

// The one writer of a run folder: an exclusive lock on <dir>/.bcpo.lock (which holds the
// writer's pid) for as long as this object lives. A second writer (a training, a resume) gets
// an Error naming the holder's pid instead of interleaving its files with the first's.
class RunDirLock {
 public:
  explicit RunDirLock(const std::filesystem::path& dir);
  ~RunDirLock();
  RunDirLock(const RunDirLock&) = delete;
  RunDirLock& operator=(const RunDirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace bcpo
