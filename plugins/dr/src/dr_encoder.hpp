#pragma once
// The `dr` encoder: the domain-randomization baseline. It produces no latent (z is 0 x B), reads
// no observations and has nothing to train, so the agent sees the state alone and must act well
// across every context of the train range.
#include "bcpo/encoder.hpp"

namespace bcpo::plugins {

class DrEncoder final : public Encoder {
 public:
  int latent_dim() const override { return 0; }
  int window_length() const override { return 0; }
  bool trainable() const override { return false; }

  // mean and log_std become 0 x B, B the batch size (the columns of the windows, or of the
  // contexts when the windows carry none).
  void encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override;
  // Nothing to learn: no metrics (the trainer never schedules it).
  EncoderUpdate update(const EncoderBatch&, double, Rng&) override { return {}; }

  // The encoder has no parameters; the tag makes loading another encoder's state an error.
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;
};

}  // namespace bcpo::plugins
