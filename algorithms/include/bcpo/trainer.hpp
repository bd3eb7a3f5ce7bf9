#pragma once
// The off-policy training loop, written as small steps (collect, update, evaluate, log) so that
// the BCPO trainer can extend it rather than fork it.
//
// Per environment step: act (uniform random actions during warm-up, the agent's stochastic
// policy after), step the env, store the transition in the episode-aware replay buffer; once
// warm-up is over, `updates_per_step` agent updates on uniform minibatches. Episodes draw their
// context from the ContextSampler. Every `eval_every` steps and at the end, the deterministic
// policy is evaluated on `eval_episodes` contexts drawn once from the training distribution
// (the same contexts each time, so evaluations compare).
//
// Encoders without an observation window (dr: no z; oracle: z from the true context) run in
// this loop: z is computed per episode for acting and per sampled transition, from its
// episode's context, for updates. Encoders that read windows need the BCPO trainer.
//
// Output, in the run folder: config.yaml (the resolved config), metrics.csv (a row per training
// episode), summary.json (totals and the final evaluation).
#include <chrono>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/replay.hpp"
#include "bcpo/run_config.hpp"

namespace bcpo {

struct TrainOptions {
  std::int64_t total_steps = 20000;
  std::int64_t warmup_steps = 1000;
  int batch_size = 128;
  std::int64_t buffer_capacity = 500000;
  int updates_per_step = 1;
  std::int64_t eval_every = 5000;
  int eval_episodes = 10;
  double log_every_seconds = 10.0;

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
  double wall_seconds = 0;
  std::vector<EvalResult> evaluations;  // the last one is the final evaluation
};

class Trainer {
 public:
  // `log` receives progress lines (nullptr: quiet).
  Trainer(ConfigNode resolved, RunComponents run, std::filesystem::path run_dir,
          std::function<void(const std::string&)> log);
  TrainSummary run();

 private:
  void start_episode();
  void encode_contexts(const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean);
  Eigen::VectorXf latent_of(const Context& context);
  void collect_step();
  void update_agent();
  void finish_episode();
  EvalResult evaluate();
  void write_metrics_row();
  void flush_rows(bool final);
  void write_summary() const;

  ConfigNode config_;
  RunComponents run_;
  std::filesystem::path dir_;
  std::function<void(const std::string&)> log_;
  TrainOptions options_;
  ReplayBuffer buffer_;
  Rng env_rng_, action_rng_, replay_rng_, update_rng_, context_rng_;
  std::vector<Context> eval_contexts_;

  // The episode being collected.
  Context context_;
  Eigen::VectorXf observation_;
  StepResult result_;
  std::vector<float> action_;
  Eigen::VectorXf latent_;  // z of the episode (empty for domain randomization)
  Eigen::MatrixXf context_matrix_, latent_log_std_, episode_context_, episode_latent_;
  WindowBatch no_windows_;
  double episode_return_ = 0;
  int episode_length_ = 0;

  std::int64_t step_ = 0;
  std::int64_t episodes_ = 0;
  std::vector<std::pair<std::string, double>> last_metrics_;
  ReplaySample sample_;
  TrainSummary summary_;

  // metrics.csv: rows wait until the agent's metric names are known (the first update).
  std::vector<std::vector<std::string>> pending_rows_;
  bool header_written_ = false;
  std::vector<std::string> metric_names_;
  double last_row_time_ = 0;
  std::int64_t last_row_step_ = 0;
  double last_log_time_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// runs/<name>/seed<seed> (or `out` when given); refuses a folder that already holds a run
// unless `overwrite`.
std::filesystem::path prepare_run_dir(const ConfigNode& resolved,
                                      const std::optional<std::filesystem::path>& out,
                                      bool overwrite);

}  // namespace bcpo
