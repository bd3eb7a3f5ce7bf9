#pragma once
// The context-encoder interface: the bottleneck q(z | O_k) of BCPO (kl, infonce) and the
// baselines that share the training loop (dr: no z at all; oracle: z is the true context).
//
// Contract:
//  - latent_dim() is the size of z; 0 means the agent sees s only (domain randomization).
//  - window_length() is k, the number of first steps of an episode the encoder reads; 0 when it
//    reads no observations (dr, oracle).
//  - encode() maps a batch of windows (partial windows are zero-padded and masked) and the true
//    contexts of the samples to the mean and log standard deviation of q(z | O_k), each
//    latent_dim x B. Only an encoder with uses_true_context() may read `contexts`: the
//    trainer passes the true context so that the oracle baseline fits the same interface.
//  - encode() is a function of the encoder's parameters only: between two update() (or load())
//    calls it returns the same output for the same input. The trainer caches z of the replay
//    buffer's episodes and recomputes it only after an update.
//  - trainable() encoders are updated by update(), one gradient step on L_IB with the current
//    beta (the trainer's encoder schedule applies to every trainable encoder, a plugin's
//    included); the others return no metrics and are never scheduled.
//  - needs_positives(): the encoder's update() reads EncoderBatch::positives (a second window of
//    each sample's context); the trainer fills them only for such encoders.
//  - save()/load() as for Agent.
#include <cstdint>
#include <iosfwd>
#include "bcpo/export.hpp"

#include <Eigen/Core>

#include "bcpo/batch.hpp"
#include "bcpo/context.hpp"
#include "bcpo/metrics.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

struct EncoderArgs {
  int observation_dim = 0;
  int action_dim = 0;
  ContextSpace context_space;  // with the train ranges of this run
  std::uint64_t seed = 0;
};

class BCPO_API Encoder {
 public:
  virtual ~Encoder() = default;

  virtual int latent_dim() const = 0;
  virtual int window_length() const = 0;
  virtual bool trainable() const = 0;
  virtual bool uses_true_context() const { return false; }
  virtual bool needs_positives() const { return false; }

  // contexts: context_dim x B normalized to [-1, 1] over the train range.
  virtual void encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts,
                      Eigen::MatrixXf& mean, Eigen::MatrixXf& log_std) = 0;
  virtual MetricsView update(const EncoderBatch& batch, double beta, Rng& rng) = 0;

  virtual void save(std::ostream& out) const = 0;
  virtual void load(std::istream& in) = 0;
};

}  // namespace bcpo
