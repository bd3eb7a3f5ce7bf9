#pragma once
// encoder.normalize_windows: every feature at every position of a window (the s, a and s' of
// step t of O_k) standardized by the running mean and variance of that position and feature
// over the windows the encoder trained on, before the network reads it. Raw observations mix
// scales (on Ant, joint velocities of about 10 beside heights of about 0.5), and the context's
// effect on a window can be small beside the trajectory every episode shares: under a fixed
// probe the windows follow one path whose positions differ far more from each other than
// episodes differ at one position, so statistics pooled over the k positions would leave that
// small spread small (a ridge read-out of kappa on Ant's probe windows: R^2 0.99 with
// per-position statistics). Masked (missing) steps stay 0 and are not counted.
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "bcpo/batch.hpp"
#include "bcpo/nn/serialize.hpp"

namespace bcpo::kl {

class WindowStandardizer {
 public:
  WindowStandardizer() = default;
  WindowStandardizer(Eigen::Index step_size, Eigen::Index window);

  // Folds the valid steps of `windows` into the running statistics of their positions (Chan et
  // al.'s parallel update, in double: the same batches give the same bits).
  void observe(const WindowBatch& windows);
  // `out` = `in` standardized (clipped to [-kClip, kClip]); a position never observed is read
  // with mean 0 and std 1, clipped the same. Allocates only when `out` changes shape (encode()
  // runs it at every step of a filling window).
  void apply(const WindowBatch& in, WindowBatch& out) const;

  // Valid steps observed at position t.
  double count(Eigen::Index t) const { return counts_[t]; }
  void save(nn::ArchiveWriter& w, const std::string& prefix) const;
  std::string check(const nn::ArchiveReader& r, const std::string& prefix) const;
  void load(const nn::ArchiveReader& r, const std::string& prefix);

  static constexpr float kClip = 10.0f;
  static constexpr double kVarianceFloor = 1e-4;  // std >= 0.01: a constant feature stays near 0

 private:
  Eigen::Index step_size_ = 0, window_ = 0;
  Eigen::VectorXd counts_;     // window_
  Eigen::VectorXd mean_, m2_;  // window_ * step_size_, position-major as in WindowBatch::steps
  // What apply() uses, derived from the statistics whenever they change (mean 0 and std 1
  // where a position has no count).
  Eigen::VectorXf mean_f_, inv_std_f_;
  // observe()'s scratch (one position's batch moments), kept so an update allocates nothing.
  Eigen::VectorXd batch_mean_, batch_m2_, difference_;
  void derive_scale();
};

}  // namespace bcpo::kl
