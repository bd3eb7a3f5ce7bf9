#pragma once
// encoder.window_next_state: delta. Each step (s, a, s') of a window becomes (s, a, s' - s):
// what the physics did over the step rather than where it left the body. Where each episode
// starts from its own noisy state, s' repeats most of s; the change is what a mass scale moves
// (a small read-out on Ant's probe windows: R^2 0.87 from 250 windows against 0.52 for s').
#include <Eigen/Core>

#include "bcpo/batch.hpp"

namespace bcpo::kl {

// `out` = `in` with s' replaced by s' - s in every step (masked steps are zeros and stay so).
// Allocates only when `out` changes shape.
inline void next_state_deltas(const WindowBatch& in, WindowBatch& out, Eigen::Index obs_dim,
                              Eigen::Index act_dim) {
  out.steps = in.steps;
  out.mask = in.mask;
  const Eigen::Index step = 2 * obs_dim + act_dim, k = in.mask.rows(), n = in.mask.cols();
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index t = 0; t < k; ++t) {
      const Eigen::Index first = t * step;
      out.steps.col(b).segment(first + obs_dim + act_dim, obs_dim) -=
          in.steps.col(b).segment(first, obs_dim);
    }
  }
}

}  // namespace bcpo::kl
