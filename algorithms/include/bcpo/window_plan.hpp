#pragma once
// How an episode's window O_k is taken, for every place that acts (the trainer's collection and
// evaluation, bcpo eval, embed and render, the Python package): from which step it starts
// (encoder.window_start) and whose actions fill it (train.window_actions).
//
// With window_actions: probe, step t of every episode's window plays action t of one fixed
// sequence instead of the policy's: a known input, as in system identification, so that windows
// differ between episodes by the context and the reset noise only. The policy's own actions,
// sampled in training, can bury the context's effect: on Ant, a linear read-out of kappa from
// 10-step windows has R^2 below 0 under random actions and 0.98 under one fixed sequence
// (docs/results.md).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "bcpo/rng.hpp"
#include "bcpo/spaces.hpp"

namespace bcpo {

enum class WindowActions { policy, probe };

WindowActions parse_window_actions(const std::string& text);  // throws bcpo::Error
const char* to_string(WindowActions actions);

struct WindowPlan {
  int start = 0;  // encoder.window_start: O_k is steps start .. start + k - 1
  WindowActions actions = WindowActions::policy;
  std::uint64_t probe_seed = 0;  // train.probe_seed: which sequence
  double probe_scale = 1.0;      // train.probe_scale: its range, a share of each bound's half-width
  BoxSpace action_bounds;        // the probe's range (the env's action space)
};

// The probe sequence: action t uniform over the bounds (or over `scale` of their half-width
// around their middle), the same for every episode, run and engine with the same seed, scale
// and action space. Generated in order as far as asked, so the actions
// do not depend on which steps were asked for first.
class ProbeActions {
 public:
  ProbeActions() = default;
  // Throws when a bound is not finite (a probe needs a bounded action space).
  ProbeActions(std::uint64_t seed, const BoxSpace& bounds, double scale = 1.0);
  std::span<const float> at(int step);

 private:
  BoxSpace bounds_;
  double scale_ = 1.0;
  Rng rng_{0};
  std::vector<float> actions_;  // steps generated so far, row-major
};

}  // namespace bcpo
