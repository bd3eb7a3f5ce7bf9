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
//    included); the others are never scheduled. update() returns an EncoderUpdate: the trainer
//    reads its typed fields (the I(C;Z) estimate drives the window-sufficiency check and
//    encoder.auto_window) and logs its named metrics.
//  - needs_positives(): the encoder's update() reads EncoderBatch::positives (a second window of
//    each sample's context); the trainer fills them only for such encoders.
//  - save()/load() as for Agent.
#include <cstdint>
#include <iosfwd>
#include <limits>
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
  // For construction-time randomness only (initial parameters), through
  // Rng::derive(seed, "<plugin>-<purpose>"); update() draws from the Rng it is given.
  std::uint64_t seed = 0;
  // Threads an update may use (train.threads: 1 or 2); results must not depend on it
  // (bcpo/parallel.hpp says how). update() runs in the trainer's floating-point mode, as an
  // agent's does (AgentArgs::threads).
  int threads = 1;
};

// What one update() reports. NaN means "not computed".
struct EncoderUpdate {
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  double loss = kNone;  // L_IB of the batch (metrics.csv: ib_loss)
  double rate = kNone;  // the bottleneck term, KL(q(z | O_k) || r(z)) in nats (ib_kl)
  // I(C; Z) in nats, estimated on this batch (EncoderBatch::context_bins and num_bins give the
  // binned context): the trainer compares it with the Fano bound of those bins to decide
  // whether the window identifies the context (the warning, encoder.auto_window).
  // bcpo/nn/window_encoder.hpp has the centroid estimate kl and infonce report. A trainable encoder
  // that leaves it NaN gets a warning and no sufficiency check; with auto_window it is an error.
  double mi_estimate = kNone;
  // Every diagnostic by name (the typed ones may repeat here), logged as encoder_<name>
  // columns; the names must not change from one update to the next.
  MetricsView metrics;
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
  virtual EncoderUpdate update(const EncoderBatch& batch, double beta, Rng& rng) = 0;

  virtual void save(std::ostream& out) const = 0;
  virtual void load(std::istream& in) = 0;
};

}  // namespace bcpo
