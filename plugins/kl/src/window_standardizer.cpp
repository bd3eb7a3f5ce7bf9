#include "window_standardizer.hpp"

#include <algorithm>
#include <cmath>

namespace bcpo::kl {

WindowStandardizer::WindowStandardizer(Eigen::Index step_size)
    : step_size_(step_size),
      mean_(Eigen::VectorXd::Zero(step_size)),
      m2_(Eigen::VectorXd::Zero(step_size)) {}

void WindowStandardizer::observe(const WindowBatch& windows) {
  const Eigen::Index k = windows.mask.rows(), n = windows.mask.cols();
  double batch_count = 0;
  Eigen::VectorXd batch_mean = Eigen::VectorXd::Zero(step_size_);
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index t = 0; t < k; ++t) {
      if (windows.mask(t, b) == 0.0f)
        continue;
      batch_mean += windows.steps.col(b).segment(t * step_size_, step_size_).cast<double>();
      ++batch_count;
    }
  }
  if (batch_count == 0)
    return;
  batch_mean /= batch_count;
  Eigen::VectorXd batch_m2 = Eigen::VectorXd::Zero(step_size_);
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index t = 0; t < k; ++t) {
      if (windows.mask(t, b) == 0.0f)
        continue;
      const Eigen::VectorXd d =
          windows.steps.col(b).segment(t * step_size_, step_size_).cast<double>() - batch_mean;
      batch_m2 += d.cwiseProduct(d);
    }
  }
  const double total = count_ + batch_count;
  const Eigen::VectorXd delta = batch_mean - mean_;
  mean_ += delta * (batch_count / total);
  m2_ += batch_m2 + delta.cwiseProduct(delta) * (count_ * batch_count / total);
  count_ = total;
  derive_scale();
}

void WindowStandardizer::derive_scale() {
  mean_f_ = mean_.cast<float>();
  inv_std_f_ = ((m2_ / count_).array() + kVarianceFloor).sqrt().inverse().matrix().cast<float>();
}

void WindowStandardizer::apply(const WindowBatch& in, WindowBatch& out) const {
  out.steps = in.steps;
  out.mask = in.mask;
  if (count_ == 0)
    return;
  const Eigen::Index k = in.mask.rows(), n = in.mask.cols();
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index t = 0; t < k; ++t) {
      if (in.mask(t, b) == 0.0f)
        continue;
      auto step = out.steps.col(b).segment(t * step_size_, step_size_);
      step = ((step - mean_f_).cwiseProduct(inv_std_f_)).cwiseMax(-kClip).cwiseMin(kClip);
    }
  }
}

void WindowStandardizer::save(nn::ArchiveWriter& w, const std::string& prefix) const {
  w.add_number(prefix + ".count", count_);
  w.add(prefix + ".mean", Eigen::MatrixXd(mean_));
  w.add(prefix + ".m2", Eigen::MatrixXd(m2_));
}

std::string WindowStandardizer::check(const nn::ArchiveReader& r, const std::string& prefix) const {
  std::string problems;
  if (!r.has(prefix + ".count"))
    problems += "\n  " + prefix + ".count: missing (saved without encoder.normalize_windows?)";
  for (const char* part : {".mean", ".m2"}) {
    const std::string why = r.check(prefix + part, nn::kFloat64Record, step_size_, 1);
    if (!why.empty())
      problems += "\n  " + prefix + part + ": " + why;
  }
  return problems;
}

void WindowStandardizer::load(const nn::ArchiveReader& r, const std::string& prefix) {
  count_ = r.number(prefix + ".count");
  Eigen::MatrixXd m(step_size_, 1);
  r.get(prefix + ".mean", m);
  mean_ = m.col(0);
  r.get(prefix + ".m2", m);
  m2_ = m.col(0);
  if (count_ > 0)
    derive_scale();
}

}  // namespace bcpo::kl
