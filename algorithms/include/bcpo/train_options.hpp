#pragma once
// The trainer's `train:` section: its schema, its reader and every check across its keys (and the
// encoder's window keys), in one place, as each plugin keeps config_schema() beside
// options_from_config(). `bcpo train`, `bcpo config check`, `bcpo grid` and the Trainer all read
// a run's options through validate_run, so a config one of them accepts, all of them accept.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/run_config.hpp"

namespace bcpo {

ConfigSchema train_schema();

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
  bool tensorboard = false;  // <run>/tb/ event files (tensorboard_log.hpp)

  // The encoder schedule (trainable encoders only).
  std::int64_t encoder_pretrain_steps = 1000;
  int encoder_updates = 50;
  std::int64_t encoder_updates_per_steps = 0;  // 0: N_enc per episode; T: N_enc per T steps
  bool encoder_update_blocks = false;          // with T: the N_enc of each T steps together
  int encoder_window_shift = 0;  // n: training windows start 0..n steps after O_k's start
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
  std::int64_t mi_heldout_every = 0;  // n: one episode in n held out of the encoder's batches
  bool sufficiency_heldout = false;   // sufficiency_estimate: heldout

  // Reads the validated `train` section; cross-key problems are ConfigErrors with the key.
  static TrainOptions from_config(const ConfigNode& root);
};

// The window keys a window encoder declares (bcpo/nn/window_encoder.hpp) as a resolved config
// holds them: `encoder.window`, `encoder.auto_window`, `encoder.max_window` (0 / false when the
// encoder has none, e.g. dr and oracle).
struct WindowKeys {
  int window = 0;
  bool auto_window = false;
  int max_window = 0;
  // The longest window the run may reach.
  int longest() const { return auto_window ? std::max(window, max_window) : window; }
};
WindowKeys window_keys(const ConfigNode& resolved);

// Every check `bcpo train` makes of a resolved run before it writes anything, and its train
// options: the cross-key checks of TrainOptions::from_config, those between the train section and
// the encoder's window keys, the final evaluation's grid, and train keys whose allocations would
// not fit in this machine's memory (train.eval_episodes, train.encoder_batch_size at the longest
// window the run may grow to). Throws ConfigError naming the key. An allocation it does not
// foresee fails in Trainer::run with an Error naming the phase and the keys that size it.
TrainOptions validate_run(const ConfigNode& resolved, const RunComponents& run);

// Train keys added after run folders and checkpoints were being written, each with the value
// a run written before it was trained with (its resolved config has no line for the key). A
// resume of such a run continues with that value, so that it ends as it would have; a grid's
// run fingerprints leave the key out at its default, so a grid begun before keeps them.
struct LaterTrainKey {
  const char* key;            // under train:, e.g. "flush_denormals"
  const char* value_before;   // e.g. "false"
  const char* default_value;  // the schema's default, as the resolved config writes it
};
const std::vector<LaterTrainKey>& later_train_keys();
// Whether a resolved config's text (a run folder's config.yaml, a checkpoint's copy) has a
// line for train.<key>.
bool resolved_config_has_train_key(const std::string& yaml, const std::string& key);

}  // namespace bcpo
