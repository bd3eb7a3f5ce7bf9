#include "bcpo/train_options.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/parallel.hpp"
#include "bcpo/tensorboard_events.hpp"

namespace bcpo {

namespace {

constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

// Physical memory (infinite when the system does not say).
double machine_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page_size = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page_size > 0 ? static_cast<double>(pages) * static_cast<double>(page_size)
                                    : std::numeric_limits<double>::infinity();
}

}  // namespace

const std::vector<LaterTrainKey>& later_train_keys() {
  // flush_denormals: before it, updates ran with IEEE subnormals.
  // final_policy: before it, the run's last policy was its result.
  // snapshot_every: before it, runs kept no snapshots.
  // encoder_updates_per_steps: before it, N_enc ran after every episode.
  // mi_heldout_every, sufficiency_estimate: before them, no episode was held out and the check
  // read the encoder's in-sample estimate.
  // encoder_update_blocks: before it, per-steps updates ran after every episode by its length.
  // encoder_window_shift: before it, the encoder trained on O_k itself only.
  // tensorboard: before it, runs wrote no event files (its default depends on the build).
  // window_actions, probe_seed, probe_scale: before them, the policy filled every window.
  static const std::vector<LaterTrainKey> keys{
      {"flush_denormals", "false", "true"},
      {"final_policy", "last", "last"},
      {"snapshot_every", "0", "0"},
      {"encoder_updates_per_steps", "0", "0"},
      {"mi_heldout_every", "0", "0"},
      {"sufficiency_estimate", "in_sample", "in_sample"},
      {"encoder_update_blocks", "false", "false"},
      {"encoder_window_shift", "0", "0"},
      {"tensorboard", "false", tensorboard::available() ? "true" : "false"},
      {"window_actions", "policy", "policy"},
      {"probe_seed", "0", "0"},
      {"probe_scale", "1", "1"}};
  return keys;
}

bool resolved_config_has_train_key(const std::string& yaml, const std::string& key) {
  // The resolved config is our own to_yaml text: train's keys are at an indent of two, and no
  // other section has these keys.
  const std::string line = "  " + key + ":";
  return yaml.rfind(line, 0) == 0 || yaml.find("\n" + line) != std::string::npos;
}

ConfigSchema train_schema() {
  ConfigSchema s;
  s.integer("total_steps", 20000, "environment steps of the whole run").at_least(1);
  s.integer("warmup_steps", 1000, "random-action steps before the first update").at_least(0);
  s.integer("batch_size", 128, "minibatch size of agent updates").at_least(1);
  s.integer("buffer_capacity", 500000, "replay buffer capacity in transitions").at_least(1);
  s.integer("updates_per_step", 1, "agent updates per environment step (N_rl)").at_least(1);
  s.integer("threads", default_run_threads(),
            "threads of the agent's and the encoder's updates, 1 or 2 (default: 2 where the "
            "machine has two cores); results are bit-identical for either")
      .at_least(1)
      .at_most(kMaxRunThreads);
  s.boolean("flush_denormals", true,
            "the networks' updates flush subnormal floats (< 1.2e-38) to zero, as -Ofast "
            "builds do: on x86 each operation on one costs ~100 cycles (docs/performance.md)");
  s.number("log_every_seconds", 10.0,
           "seconds between progress lines (and between flushes of the TensorBoard log)")
      .greater_than(0);
  s.boolean("tensorboard", tensorboard::available(),
            "write TensorBoard event files in <run>/tb/ as the run goes: metrics.csv's columns, "
            "the evaluations, the config and its hyperparameters (docs/plots.md; default: true "
            "on a build with libprotobuf)");
  s.integer("eval_every", 5000, "environment steps between evaluations (0: only at the end)")
      .at_least(0);
  s.integer("eval_episodes", 10, "episodes per evaluation").at_least(1);
  s.string("final_policy", "last",
           "the run's result (final evaluation, grid evaluation, model/): its last policy, or "
           "the best one of its evaluations (the latest among equals; the last policy when none "
           "beats it)")
      .one_of({"last", "best"});
  s.integer("checkpoint_every", 0, "environment steps between checkpoints (0: only at the end)")
      .at_least(0);
  s.integer("snapshot_every", 0,
            "environment steps between model snapshots in snapshots/step_<S>/, the layout of "
            "model/, for `bcpo eval` and `bcpo embed --snapshot S` (0: none)")
      .at_least(0);
  s.integer("warmup_episodes", 0,
            "W: complete random episodes before learning (warm-up also lasts warmup_steps)")
      .at_least(0);
  s.string("eval_grid", "ood",
           "context grid of the final evaluation (in, ood, extreme or A:B:STEP scale factors)");
  s.integer("eval_grid_episodes", 3, "episodes per grid point in the final evaluation (0: off)")
      .at_least(0);
  // The encoder schedule of BCPO (ignored for encoders that do not train: dr, oracle).
  s.integer("encoder_pretrain_steps", 1000, "P: encoder updates at the end of the warm-up")
      .at_least(0);
  s.integer("encoder_updates", 50, "N_enc: encoder updates after each episode").at_least(0);
  s.integer("encoder_updates_per_steps", 0,
            "T: 0 runs N_enc after every episode (the seed's schedule, whose episodes all last T "
            "steps); T > 0 runs N_enc per T environment steps, each episode getting its share by "
            "its length (for tasks whose episodes end early: Hopper, Walker2d, Humanoid)")
      .at_least(0);
  s.boolean("encoder_update_blocks", false,
            "with encoder_updates_per_steps T > 0: run the N_enc updates of each T steps "
            "together, after the episode that completes them, instead of a share after every "
            "episode (z cached for the agent's batches then stays valid for T steps instead of "
            "one episode)");
  s.integer("encoder_batch_size", 256, "windows per encoder update").at_least(2);
  s.integer("encoder_window_shift", 0,
            "n: each encoder sample's window starts 0..n steps (uniformly) after O_k's start, "
            "so an episode gives n + 1 distinct training windows instead of one (the policy "
            "still acts on O_k); 0: O_k only")
      .at_least(0)
      .at_most(100000);
  s.integer("recent_episodes", 100, "M: encoder batches come from the newest M episodes")
      .at_least(1);
  s.number("importance_clip", 0.2,
           "eps: importance weights of encoder samples are clipped to [1 - eps, 1 + eps] (0: "
           "every weight 1; a large eps such as 1e9: unclipped)")
      .at_least(0);
  s.number("partial_windows", 0.25,
           "fraction of encoder samples cut to a partial window (the policy acts on those while "
           "t < k)")
      .at_least(0)
      .at_most(1);
  s.number("beta_start", 1e-4, "IB weight beta at the end of the warm-up").at_least(0);
  s.number("beta_end", 0.1, "IB weight beta at the end of the annealing").at_least(0);
  s.integer("beta_anneal_steps", 0,
            "environment steps of the linear beta annealing after warm-up (0: the rest of the "
            "run)")
      .at_least(0);
  s.string("latent", "sample",
           "z of the agent in training: a sample of q(z | O) (one per episode / batch) or its mean")
      .one_of({"sample", "mean"});
  s.integer("mi_bins", 8, "N: context bins of the I(C;Z) estimate (split over the varied features)")
      .at_least(2)
      .at_most(4096);
  s.number("fano_delta", 0.1, "delta of the Fano bound (1 - delta) log N - log 2")
      .at_least(0)
      .at_most(1);
  s.integer("window_patience", 20,
            "episodes the I(C;Z) estimate may stay below the Fano bound before a warning (and "
            "encoder.auto_window)")
      .at_least(1);
  s.integer("mi_heldout_every", 0,
            "n: one episode in n (a seeded choice, every n-th id) never enters the encoder's "
            "batches; I(C;Z) is also estimated on their windows (metrics.csv mi_heldout), a "
            "classifier fit on four fifths of them and scored on the fifth, with a fitted "
            "temperature (0: off)")
      .at_least(0);
  s.string("sufficiency_estimate", "in_sample",
           "the I(C;Z) estimate the window-sufficiency warning and encoder.auto_window act on: "
           "the encoder's own on its training batches (in_sample), or the one on held-out "
           "episodes (heldout, needs mi_heldout_every >= 2)")
      .one_of({"in_sample", "heldout"});
  s.string("window_actions", "policy",
           "who acts while the encoder's window O_k fills, in training and every evaluation: "
           "the policy, or probe: one fixed sequence of actions (uniform over the action bounds, "
           "from probe_seed), the same in every episode, so that windows differ by the context "
           "rather than by the actions")
      .one_of({"policy", "probe"});
  s.integer("probe_seed", 0, "the seed of window_actions: probe's sequence").at_least(0);
  s.number("probe_scale", 1.0,
           "the probe's range: this share of each action's half-range around its middle (1: "
           "the whole bounds), for tasks a strong push ends early")
      .greater_than(0)
      .at_most(1);
  return s;
}

namespace {
// The final evaluation's grid, read as the trainer reads it at the run's end: a bad one fails
// at the start (and in `bcpo config check`), naming train.eval_grid.
void check_eval_grid(const ContextSpace& space, const TrainOptions& options,
                     const ConfigSection& train) {
  if (options.eval_grid_episodes <= 0)
    return;
  try {
    make_context_grid(space, options.eval_grid);
  } catch (const Error& e) {
    train.fail("eval_grid", e.what());
  }
}
}  // namespace

TrainOptions TrainOptions::from_config(const ConfigNode& root) {
  TrainOptions o;
  const ConfigSection train(*root.find("train"), "train");
  o.total_steps = train.integer("total_steps");
  o.warmup_steps = train.integer("warmup_steps");
  o.warmup_episodes = train.integer("warmup_episodes");
  o.batch_size = train.count("batch_size");
  o.buffer_capacity = train.integer("buffer_capacity");
  o.updates_per_step = train.count("updates_per_step");
  o.threads = train.count("threads");
  o.flush_denormals = train.boolean("flush_denormals");
  o.eval_every = train.integer("eval_every");
  o.checkpoint_every = train.integer("checkpoint_every");
  o.snapshot_every = train.integer("snapshot_every");
  o.eval_episodes = train.count("eval_episodes");
  o.keep_best_policy = train.string("final_policy") == "best";
  o.eval_grid = train.string("eval_grid");
  o.eval_grid_episodes = train.count("eval_grid_episodes");
  o.log_every_seconds = train.number("log_every_seconds");
  o.tensorboard = train.boolean("tensorboard");
  if (o.tensorboard && !tensorboard::available())
    train.fail("tensorboard", std::string(tensorboard::kBuildHint) + "; or set it to false");
  o.encoder_pretrain_steps = train.integer("encoder_pretrain_steps");
  o.encoder_updates = train.count("encoder_updates");
  o.encoder_updates_per_steps = train.integer("encoder_updates_per_steps");
  o.encoder_update_blocks = train.boolean("encoder_update_blocks");
  o.encoder_window_shift = static_cast<int>(train.integer("encoder_window_shift"));
  o.encoder_batch_size = train.count("encoder_batch_size");
  o.recent_episodes = train.count("recent_episodes");
  o.importance_clip = train.number("importance_clip");
  o.partial_windows = train.number("partial_windows");
  o.beta_start = train.number("beta_start");
  o.beta_end = train.number("beta_end");
  o.beta_anneal_steps = train.integer("beta_anneal_steps");
  o.sample_latent = train.string("latent") == "sample";
  o.mi_bins = train.count("mi_bins");
  o.fano_delta = train.number("fano_delta");
  o.window_patience = train.count("window_patience");
  o.mi_heldout_every = train.integer("mi_heldout_every");
  o.sufficiency_heldout = train.string("sufficiency_estimate") == "heldout";
  if (o.mi_heldout_every == 1) {
    train.fail("mi_heldout_every",
               "1 would hold every episode out of the encoder's batches: take n >= 2 (one "
               "episode in n held out), or 0 for none");
  }
  if (o.sufficiency_heldout && o.mi_heldout_every < 2) {
    train.fail("sufficiency_estimate",
               "heldout needs episodes held out of the encoder's batches: set "
               "train.mi_heldout_every to n >= 2 (one episode in n)");
  }
  if (o.batch_size > o.warmup_steps && o.warmup_steps < o.total_steps) {
    train.fail("batch_size", "a batch of " + std::to_string(o.batch_size) +
                                 " is larger than the buffer's content at the first update (" +
                                 std::to_string(o.warmup_steps) +
                                 " warm-up transitions): raise train.warmup_steps or lower "
                                 "train.batch_size");
  }
  // Each snapshot is a model folder (megabytes): a typo such as snapshot_every=1 would fill
  // the disk.
  constexpr std::int64_t kMaxSnapshots = 1000;
  if (o.snapshot_every > 0 && o.total_steps / o.snapshot_every > kMaxSnapshots) {
    train.fail("snapshot_every",
               fmt::format("would write {} snapshots of the model over {} steps "
                           "(at most {}): take a larger interval",
                           o.total_steps / o.snapshot_every, o.total_steps, kMaxSnapshots));
  }
  if (o.batch_size > o.buffer_capacity) {
    train.fail("batch_size",
               "is larger than train.buffer_capacity (" + std::to_string(o.buffer_capacity) + ")");
  }
  if (o.encoder_updates_per_steps > 0 && o.encoder_updates == 0) {
    train.fail("encoder_updates_per_steps",
               fmt::format("runs train.encoder_updates = 0 encoder updates per {} steps: set "
                           "train.encoder_updates above 0, or encoder_updates_per_steps to 0",
                           o.encoder_updates_per_steps));
  }
  if (o.encoder_window_shift > 0 && train.string("window_actions") == "probe") {
    train.fail("encoder_window_shift",
               fmt::format("shifts training windows up to {} steps past O_k's start, past the "
                           "steps train.window_actions: probe fills with its sequence, so the "
                           "encoder would train on windows of the policy's actions it never "
                           "reads: set one of the two to its default",
                           o.encoder_window_shift));
  }
  if (o.encoder_update_blocks && o.encoder_updates_per_steps == 0) {
    train.fail("encoder_update_blocks",
               "groups the updates of train.encoder_updates_per_steps steps, which is 0 (N_enc "
               "after every episode): set encoder_updates_per_steps, or encoder_update_blocks to "
               "false");
  }
  return o;
}

WindowKeys window_keys(const ConfigNode& resolved) {
  WindowKeys keys;
  const ConfigNode* section = resolved.find("encoder");
  if (section == nullptr)
    return keys;
  const auto integer = [&](const char* key) {
    const ConfigNode* value = section->find(key);
    return value ? static_cast<int>(parse_integer(*value).value_or(0)) : 0;
  };
  const ConfigNode* auto_window = section->find("auto_window");
  keys.window = integer("window");
  keys.auto_window = auto_window != nullptr && auto_window->text() == "true";
  keys.max_window = integer("max_window");
  return keys;
}

namespace {

// Read against each other: with auto_window the window grows from `window` to `max_window`,
// never shrinks.
void check_window_keys(const ConfigNode& resolved) {
  const WindowKeys keys = window_keys(resolved);
  if (keys.auto_window && keys.window > 0 && keys.max_window > 0 && keys.max_window < keys.window) {
    ConfigSection(*resolved.find("encoder"), "encoder")
        .fail("max_window",
              fmt::format("{} is below encoder.window = {}: with encoder.auto_window: true the "
                          "window grows from window up to max_window; raise max_window to at "
                          "least {}, or set auto_window: false",
                          keys.max_window, keys.window, keys.window));
  }
}

}  // namespace

TrainOptions validate_run(const ConfigNode& resolved, const RunComponents& run) {
  TrainOptions options = TrainOptions::from_config(resolved);
  const ConfigSection train(*resolved.find("train"), "train");
  const double memory = machine_memory_bytes();
  const auto refuse_over_memory = [&](const char* key, double bytes, const std::string& what) {
    if (bytes > memory) {
      train.fail(key, fmt::format("{} need {:.1f} GiB, more than this machine's memory "
                                  "({:.1f} GiB)",
                                  what, bytes / kGiB, memory / kGiB));
    }
  };
  check_eval_grid(run.context_space, options, train);
  check_window_keys(resolved);
  const auto features = static_cast<double>(run.context_space.size());
  // An evaluation context per episode (a vector of the features' values) and its return.
  refuse_over_memory("eval_episodes",
                     static_cast<double>(options.eval_episodes) *
                         (sizeof(Context) + 8 * features + 32 + sizeof(double)),
                     fmt::format("{} evaluation episodes", options.eval_episodes));
  if (run.encoder && run.encoder->trainable() && run.encoder->window_length() > 0 && run.env) {
    // The encoder's minibatch of windows (with as many positives for InfoNCE) at the longest
    // window the run may reach: what the trainer itself allocates; the encoder's activations
    // come on top.
    const int k = std::max(run.encoder->window_length(), window_keys(resolved).longest());
    const EnvInfo& info = run.env->info();
    const double step_floats = 2.0 * static_cast<double>(info.observation_space.dim()) +
                               static_cast<double>(info.action_space.dim()) +
                               1;  // (s, a, s') and the mask
    const double copies = run.encoder->needs_positives() ? 2 : 1;
    refuse_over_memory(
        "encoder_batch_size",
        static_cast<double>(options.encoder_batch_size) * 4.0 * k * step_floats * copies,
        fmt::format("{} windows of up to {} steps per encoder update", options.encoder_batch_size,
                    k));
  }
  return options;
}

}  // namespace bcpo
