#pragma once
// Acting in one episode with an agent and a context encoder: the latent z the agent sees at each
// step. Shared by the trainer (collection and evaluation), `bcpo eval` and `bcpo embed`, so every
// place that acts computes z the same way.
//
// - Window encoders (kl, infonce; window_length() = k > 0): while t < k the encoder reads the
//   partial window of the steps so far (zero-padded, masked; at t = 0 an empty window); from
//   t = k on, z is that of the full window O_k and stays fixed for the rest of the episode.
//   With a window start m (encoder.window_start), O_k is steps m .. m + k - 1: z is the empty
//   window's until step m, then the partial window's as above.
// - Window-free encoders (oracle): z from the episode's true context, normalized over the train
//   range. dr and a missing encoder: z is empty.
// - z is the mean of q(z | O) when `sample` is false (evaluation); otherwise mu + sigma * eps with
//   one eps drawn per episode, so an episode acts on one consistent draw of the latent.
#include <span>
#include <vector>

#include <Eigen/Core>

#include "bcpo/agent.hpp"
#include "bcpo/batch.hpp"
#include "bcpo/context.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/window_plan.hpp"

namespace bcpo {

class ContextualPolicy {
 public:
  // `encoder` may be null (no z). The pointers must outlive this object. `plan`: the run's
  // window start and actions (RunComponents::window); a probe needs a window encoder.
  ContextualPolicy(Agent* agent, Encoder* encoder, const ContextSpace& space, int observation_dim,
                   int action_dim, const WindowPlan& plan = {});

  int latent_dim() const { return latent_dim_; }
  int window_length() const { return window_; }
  int window_start() const { return window_start_; }
  // Whether z is final for this episode (O_k recorded whole; always for window-free encoders).
  bool window_full() const { return recorded_ >= window_start_ + window_; }
  // Whether the next act() plays the probe sequence (window_actions: probe, inside O_k).
  bool probing() const {
    return probe_ && recorded_ >= window_start_ && recorded_ < window_start_ + window_;
  }

  // Starts an episode at `context`; draws the episode's eps from `rng` when `sample`.
  void begin(const Context& context, bool sample, Rng& rng);
  // The agent's action for `observation` with the current z (deterministic: the policy's mode);
  // while probing(), the probe's action for this step (no draw from `rng`).
  void act(std::span<const float> observation, bool deterministic, Rng& rng,
           std::span<float> action);
  // Records the step just taken; while the window fills, z is recomputed.
  void record(std::span<const float> observation, std::span<const float> action,
              std::span<const float> next_observation);

  // Makes act() use `z` instead of the inferred latent until clear_pinned_latent() (the
  // diagnostic "does the agent use z?": act in one context with the z of another). The window is
  // still recorded and latent() still reports the inferred z. Throws when the size is not
  // latent_dim().
  void pin_latent(std::span<const float> z);
  void clear_pinned_latent() { pinned_ = false; }

  // The z inferred for the current window (what act() uses unless a latent is pinned).
  std::span<const float> latent() const {
    return {latent_.data(), static_cast<std::size_t>(latent_.size())};
  }
  // The mean and log std of q for the current window (empty for window-free encoders).
  const Eigen::MatrixXf& latent_mean() const { return mean_; }
  const Eigen::MatrixXf& latent_log_std() const { return log_std_; }
  int steps_recorded() const { return recorded_; }

 private:
  void refresh();

  Agent* agent_;
  Encoder* encoder_;
  const ContextSpace* space_;
  int observation_dim_, action_dim_, latent_dim_ = 0, window_ = 0, window_start_ = 0;
  bool sample_ = false, pinned_ = false, probe_ = false;
  ProbeActions probe_actions_;
  int recorded_ = 0;
  WindowBatch window_batch_;  // one column
  Eigen::MatrixXf context_, mean_, log_std_;
  Eigen::VectorXf latent_, eps_, pinned_latent_;
};

}  // namespace bcpo
