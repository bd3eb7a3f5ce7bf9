#pragma once
// Minibatches passed from the trainer to agents and encoders. Layout: one column per sample
// (Eigen's default column-major storage keeps each sample contiguous), so a batch of B
// observations of dimension n is an n x B matrix.
#include <Eigen/Core>

namespace bcpo {

// Off-policy transitions with the latent z of each transition's episode, recomputed by the
// trainer with the current encoder (z is never stored in the replay buffer).
struct TransitionBatch {
  Eigen::MatrixXf observations;       // obs_dim x B
  Eigen::MatrixXf actions;            // act_dim x B
  Eigen::VectorXf rewards;            // B
  Eigen::MatrixXf next_observations;  // obs_dim x B
  // 1 where the next state is terminal (no bootstrapping); 0 for ordinary steps and for
  // truncation at the time limit.
  Eigen::VectorXf terminated;  // B
  Eigen::MatrixXf latents;     // latent_dim x B (0 x B for domain randomization)
  Eigen::Index size() const { return observations.cols(); }
};

// The first k steps of episodes, each step flattened as (s, a, s'), zero-padded past the end of
// a partial window, with a mask of the steps present. Step-major: column b is one window, and
// its rows are step 0's (s, a, s'), then step 1's, ... (D = 2 * obs_dim + act_dim rows a step):
//
//   rows [0, D)      s_0 a_0 s'_0       mask row 0: 1
//   rows [D, 2D)     s_1 a_1 s'_1       mask row 1: 1
//   ...
//   rows [tD, kD)    0 ... 0            mask rows t..k-1: 0 (a window of t < k steps)
struct WindowBatch {
  Eigen::MatrixXf steps;  // k * (2 * obs_dim + act_dim) x B
  Eigen::MatrixXf mask;   // k x B, 1 for a step present, 0 for padding
  Eigen::Index size() const { return steps.cols(); }
};

// What an encoder update sees: windows of recent episodes and what each sample's context is.
struct EncoderBatch {
  WindowBatch windows;
  // A second window of the same context for each sample, filled only for encoders whose
  // needs_positives() is true. The trainer gives a window of k steps from later in the same
  // episode (disjoint from O_k) when the episode has at least 2k steps, else O_k of another
  // recent episode in the same context bin (else the sample's own O_k). Negatives are the other
  // samples' positives, some of which may share the anchor's bin.
  WindowBatch positives;
  Eigen::MatrixXf contexts;      // context_dim x B, normalized to [-1, 1] over the train range
  Eigen::VectorXi context_bins;  // B, the bin of each sample's context (0 .. num_bins-1)
  int num_bins = 1;
  Eigen::VectorXf weights;  // B, clipped importance weights (1 when not reweighting)
  // One transition of each sample's episode, for a label-free next-state decoder.
  Eigen::MatrixXf observations;       // obs_dim x B
  Eigen::MatrixXf actions;            // act_dim x B
  Eigen::MatrixXf next_observations;  // obs_dim x B
  Eigen::Index size() const { return windows.size(); }
};

}  // namespace bcpo
