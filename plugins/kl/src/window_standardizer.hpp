#pragma once
// encoder.normalize_windows: each step feature of a window (the s, a and s' of one step; the k
// steps share one statistic per feature) standardized by the running mean and variance of the
// windows the encoder trained on, before the network reads it. Raw observations mix scales (on
// Ant, joint velocities of about 10 beside heights of about 0.5), and the context's effect on a
// window can be small beside the common trajectory. Masked (missing) steps stay 0.
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "bcpo/batch.hpp"
#include "bcpo/nn/serialize.hpp"

namespace bcpo::kl {

class WindowStandardizer {
 public:
  WindowStandardizer() = default;
  explicit WindowStandardizer(Eigen::Index step_size);

  // Folds the valid steps of `windows` into the running statistics (Chan et al.'s parallel
  // update, in double: the same batches give the same bits).
  void observe(const WindowBatch& windows);
  // `out` = `in` standardized (clipped to [-kClip, kClip]); `in` unchanged before any observe().
  // Allocates only when `out` changes shape (encode() runs it at every step of a filling window).
  void apply(const WindowBatch& in, WindowBatch& out) const;

  double count() const { return count_; }
  void save(nn::ArchiveWriter& w, const std::string& prefix) const;
  std::string check(const nn::ArchiveReader& r, const std::string& prefix) const;
  void load(const nn::ArchiveReader& r, const std::string& prefix);

  static constexpr float kClip = 10.0f;
  static constexpr double kVarianceFloor = 1e-4;  // std >= 0.01: a constant feature stays near 0

 private:
  Eigen::Index step_size_ = 0;
  double count_ = 0;
  Eigen::VectorXd mean_, m2_;
  // What apply() uses, derived from the statistics whenever they change.
  Eigen::VectorXf mean_f_, inv_std_f_;
  void derive_scale();
};

}  // namespace bcpo::kl
