#include "bcpo/sufficiency_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bcpo {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

SufficiencyEstimate HeldOutMiEstimator::operator()(const Eigen::MatrixXf& train_means,
                                                   const Eigen::VectorXi& train_bins,
                                                   const Eigen::MatrixXf& heldout_means,
                                                   const Eigen::VectorXi& heldout_bins,
                                                   int num_bins) {
  SufficiencyEstimate out;
  const Eigen::Index d = train_means.rows(), n = train_means.cols(), m = heldout_means.cols();
  if (n == 0 || m == 0 || d == 0 || num_bins < 1 || heldout_means.rows() != d)
    return out;
  // The classifier, from the training windows.
  centroids_.setZero(d, num_bins);
  Eigen::VectorXd counts = Eigen::VectorXd::Zero(num_bins);
  for (Eigen::Index b = 0; b < n; ++b) {
    centroids_.col(train_bins[b]) += train_means.col(b).cast<double>();
    counts[train_bins[b]] += 1;
  }
  int classes = 0;
  log_priors_.resize(num_bins);
  for (int j = 0; j < num_bins; ++j) {
    if (counts[j] > 0) {
      ++classes;
      centroids_.col(j) /= counts[j];
      log_priors_[j] = std::log(counts[j] / static_cast<double>(n));
    } else {
      log_priors_[j] = -kInf;
    }
  }
  double within = 0;
  for (Eigen::Index b = 0; b < n; ++b)
    within += (train_means.col(b).cast<double>() - centroids_.col(train_bins[b])).squaredNorm();
  double s2 = within / (static_cast<double>(std::max<Eigen::Index>(n - classes, 1)) *
                        static_cast<double>(d));
  // Every training window on its centroid (or one window per bin): a floor relative to the
  // spread of the centroids keeps the distances finite; the fitted tau absorbs the scale.
  double spread = 0;
  for (int j = 0; j < num_bins; ++j) {
    if (counts[j] > 0)
      spread = std::max(spread, centroids_.col(j).squaredNorm());
  }
  s2 = std::max(s2, 1e-12 * std::max(spread, 1e-30));

  // The held-out windows of the bins the classifier has (a bin no training window reached has
  // no class: its windows are left out): their entropy, distances and nearest centroids.
  Eigen::Index kept = 0;
  for (Eigen::Index b = 0; b < m; ++b)
    kept += counts[heldout_bins[b]] > 0 ? 1 : 0;
  if (kept == 0)
    return out;
  heldout_bins_.resize(kept);
  scaled_distances_.resize(num_bins, kept);
  Eigen::VectorXd heldout_counts = Eigen::VectorXd::Zero(num_bins);
  Eigen::Index correct = 0, column = 0;
  for (Eigen::Index b = 0; b < m; ++b) {
    if (counts[heldout_bins[b]] <= 0)
      continue;
    heldout_bins_[column] = heldout_bins[b];
    heldout_counts[heldout_bins[b]] += 1;
    double best = kInf;
    int nearest = -1;
    for (int j = 0; j < num_bins; ++j) {
      const double dist =
          counts[j] > 0
              ? (heldout_means.col(b).cast<double>() - centroids_.col(j)).squaredNorm() / (2 * s2)
              : kInf;
      scaled_distances_(j, column) = dist;
      if (dist < best) {
        best = dist;
        nearest = j;
      }
    }
    if (nearest == heldout_bins[b])
      ++correct;
    ++column;
  }
  for (int j = 0; j < num_bins; ++j) {
    if (heldout_counts[j] > 0) {
      const double p = heldout_counts[j] / static_cast<double>(kept);
      out.entropy -= p * std::log(p);
    }
  }
  out.accuracy = static_cast<double>(correct) / static_cast<double>(kept);

  // max over tau >= 0 of H - CE(tau): CE is convex in tau (a log-sum-exp of functions linear in
  // tau, less one), so a golden-section search on log tau finds it; tau = 0 is checked as well.
  double best_tau = 0, best_ce = cross_entropy(0);
  double lo = std::log(1e-4), hi = std::log(1e4);
  const double golden = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - golden * (hi - lo), x2 = lo + golden * (hi - lo);
  double f1 = cross_entropy(std::exp(x1)), f2 = cross_entropy(std::exp(x2));
  for (int i = 0; i < 60; ++i) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - golden * (hi - lo);
      f1 = cross_entropy(std::exp(x1));
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + golden * (hi - lo);
      f2 = cross_entropy(std::exp(x2));
    }
  }
  for (const auto& [log_tau, ce] : {std::pair{x1, f1}, std::pair{x2, f2}}) {
    if (ce < best_ce) {
      best_ce = ce;
      best_tau = std::exp(log_tau);
    }
  }
  out.temperature = best_tau;
  out.cross_entropy = best_ce;
  out.mi = std::clamp(out.entropy - best_ce, 0.0, out.entropy);
  return out;
}

double HeldOutMiEstimator::cross_entropy(double tau) const {
  const Eigen::Index m = scaled_distances_.cols();
  double total = 0;
  for (Eigen::Index b = 0; b < m; ++b) {
    const int own = heldout_bins_[b];
    double max_logit = -kInf;
    for (Eigen::Index j = 0; j < log_priors_.size(); ++j) {
      if (std::isfinite(log_priors_[j]))
        max_logit = std::max(max_logit, log_priors_[j] - tau * scaled_distances_(j, b));
    }
    double sum = 0;
    for (Eigen::Index j = 0; j < log_priors_.size(); ++j) {
      if (std::isfinite(log_priors_[j]))
        sum += std::exp(log_priors_[j] - tau * scaled_distances_(j, b) - max_logit);
    }
    total += max_logit + std::log(sum) - (log_priors_[own] - tau * scaled_distances_(own, b));
  }
  return total / static_cast<double>(m);
}

}  // namespace bcpo
