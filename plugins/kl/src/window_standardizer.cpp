#include "window_standardizer.hpp"

#include <algorithm>
#include <cmath>

namespace bcpo::kl {

WindowStandardizer::WindowStandardizer(Eigen::Index step_size, Eigen::Index window)
    : step_size_(step_size),
      window_(window),
      counts_(Eigen::VectorXd::Zero(window)),
      mean_(Eigen::VectorXd::Zero(step_size * window)),
      m2_(Eigen::VectorXd::Zero(step_size * window)) {
  derive_scale();
}

void WindowStandardizer::observe(const WindowBatch& windows) {
  const Eigen::Index k = std::min<Eigen::Index>(windows.mask.rows(), window_),
                     n = windows.mask.cols();
  bool changed = false;
  for (Eigen::Index t = 0; t < k; ++t) {
    const auto rows = Eigen::seqN(t * step_size_, step_size_);
    double batch_count = 0;
    Eigen::VectorXd& batch_mean = batch_mean_;
    batch_mean.setZero(step_size_);
    for (Eigen::Index b = 0; b < n; ++b) {
      if (windows.mask(t, b) == 0.0f)
        continue;
      batch_mean += windows.steps.col(b)(rows).cast<double>();
      ++batch_count;
    }
    if (batch_count == 0)
      continue;
    batch_mean /= batch_count;
    Eigen::VectorXd& batch_m2 = batch_m2_;
    Eigen::VectorXd& d = difference_;
    batch_m2.setZero(step_size_);
    for (Eigen::Index b = 0; b < n; ++b) {
      if (windows.mask(t, b) == 0.0f)
        continue;
      d = windows.steps.col(b)(rows).cast<double>() - batch_mean;
      batch_m2 += d.cwiseProduct(d);
    }
    const double before = counts_[t], total = before + batch_count;
    Eigen::VectorXd& delta = difference_;
    delta = batch_mean - mean_(rows);
    mean_(rows) += delta * (batch_count / total);
    m2_(rows) += batch_m2 + delta.cwiseProduct(delta) * (before * batch_count / total);
    counts_[t] = total;
    changed = true;
  }
  if (changed)
    derive_scale();
}

void WindowStandardizer::derive_scale() {
  mean_f_.setZero(mean_.size());
  inv_std_f_.setOnes(mean_.size());
  for (Eigen::Index t = 0; t < window_; ++t) {
    if (counts_[t] == 0)
      continue;
    const auto rows = Eigen::seqN(t * step_size_, step_size_);
    mean_f_(rows) = mean_(rows).cast<float>();
    inv_std_f_(rows) =
        ((m2_(rows) / counts_[t]).array() + kVarianceFloor).sqrt().inverse().matrix().cast<float>();
  }
}

void WindowStandardizer::apply(const WindowBatch& in, WindowBatch& out) const {
  out.steps = in.steps;
  out.mask = in.mask;
  const Eigen::Index k = std::min<Eigen::Index>(in.mask.rows(), window_), n = in.mask.cols();
  for (Eigen::Index b = 0; b < n; ++b) {
    for (Eigen::Index t = 0; t < k; ++t) {
      if (in.mask(t, b) == 0.0f)
        continue;
      const auto rows = Eigen::seqN(t * step_size_, step_size_);
      auto step = out.steps.col(b)(rows);
      step =
          ((step - mean_f_(rows)).cwiseProduct(inv_std_f_(rows))).cwiseMax(-kClip).cwiseMin(kClip);
    }
  }
}

void WindowStandardizer::save(nn::ArchiveWriter& w, const std::string& prefix) const {
  w.add(prefix + ".counts", Eigen::MatrixXd(counts_));
  w.add(prefix + ".mean", Eigen::MatrixXd(mean_));
  w.add(prefix + ".m2", Eigen::MatrixXd(m2_));
}

std::string WindowStandardizer::check(const nn::ArchiveReader& r, const std::string& prefix) const {
  if (r.has(prefix + ".count") && !r.has(prefix + ".counts")) {
    return "\n  " + prefix +
           ": saved with statistics pooled over the window's positions (the first "
           "normalize_windows, unreleased); this build keeps one per position and cannot resume "
           "it: train again, or resume with the build that saved it";
  }
  if (!r.has(prefix + ".counts"))
    return "\n  " + prefix + ": missing (saved without encoder.normalize_windows?)";
  std::string problems;
  const std::pair<const char*, Eigen::Index> parts[] = {
      {".counts", window_}, {".mean", window_ * step_size_}, {".m2", window_ * step_size_}};
  for (const auto& [part, rows] : parts) {
    const std::string why = r.check(prefix + part, nn::kFloat64Record, rows, 1);
    if (!why.empty())
      problems += "\n  " + prefix + part + ": " + why;
  }
  return problems;
}

void WindowStandardizer::load(const nn::ArchiveReader& r, const std::string& prefix) {
  Eigen::MatrixXd m(window_, 1);
  r.get(prefix + ".counts", m);
  counts_ = m.col(0);
  m.resize(window_ * step_size_, 1);
  r.get(prefix + ".mean", m);
  mean_ = m.col(0);
  r.get(prefix + ".m2", m);
  m2_ = m.col(0);
  derive_scale();
}

}  // namespace bcpo::kl
