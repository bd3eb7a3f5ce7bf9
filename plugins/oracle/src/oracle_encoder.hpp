#pragma once
// The `oracle` encoder: the privileged baseline whose z is the true context, normalized to
// [-1, 1] over each feature's train range. Only the features whose train range has positive
// width enter z: a feature fixed to one value carries no information.
#include <vector>

#include "bcpo/encoder.hpp"

namespace bcpo::plugins {

class OracleEncoder final : public Encoder {
 public:
  explicit OracleEncoder(const ContextSpace& space);

  int latent_dim() const override { return static_cast<int>(rows_.size()); }
  int window_length() const override { return 0; }
  bool trainable() const override { return false; }
  bool uses_true_context() const override { return true; }

  // contexts: context_dim x B, already normalized by the trainer. mean = the rows of the
  // non-fixed features; log_std = kLogStd everywhere (effectively deterministic).
  void encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override;
  EncoderUpdate update(const EncoderBatch&, double, Rng&) override { return {}; }

  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  // The context rows that form z, in context-space order.
  const std::vector<Eigen::Index>& rows() const { return rows_; }

  static constexpr float kLogStd = -20.0f;

 private:
  Eigen::Index context_dim_ = 0;
  std::vector<Eigen::Index> rows_;
};

}  // namespace bcpo::plugins
