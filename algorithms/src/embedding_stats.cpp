#include "bcpo/embedding_stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <Eigen/Dense>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"

namespace bcpo {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::VectorXd average_ranks(const Eigen::VectorXd& x) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(x.size()));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::sort(order.begin(), order.end(),
            [&](Eigen::Index a, Eigen::Index b) { return x[a] < x[b]; });
  Eigen::VectorXd ranks(x.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && x[order[j + 1]] == x[order[i]])
      ++j;
    const double rank = 0.5 * static_cast<double>(i + j);  // ties share their mean rank
    for (std::size_t k = i; k <= j; ++k)
      ranks[order[k]] = rank;
    i = j + 1;
  }
  return ranks;
}

double pearson(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd ca = a.array() - a.mean(), cb = b.array() - b.mean();
  const double denominator = std::sqrt(ca.squaredNorm() * cb.squaredNorm());
  return denominator > 0 ? ca.dot(cb) / denominator : kNaN;
}

// Held-out R^2 of the least-squares fit of y on [1, z] over `folds` interleaved folds.
double cross_validated_r2(const Eigen::MatrixXd& z, const Eigen::VectorXd& y, int folds) {
  const Eigen::Index n = z.rows(), columns = z.cols() + 1;
  const double sst = (y.array() - y.mean()).square().sum();
  if (!(sst > 0) || folds < 2 || n < folds)
    return kNaN;
  double sse = 0;
  for (int f = 0; f < folds; ++f) {
    const Eigen::Index held_out = (n - f + folds - 1) / folds;  // rows i = f, f + folds, ...
    const Eigen::Index kept = n - held_out;
    if (kept < columns)
      return kNaN;  // fewer training rows than coefficients: the probe is not determined
    Eigen::MatrixXd x(kept, columns);
    Eigen::VectorXd target(kept);
    for (Eigen::Index i = 0, r = 0; i < n; ++i) {
      if (i % folds == f)
        continue;
      x(r, 0) = 1;
      x.row(r).tail(z.cols()) = z.row(i);
      target[r++] = y[i];
    }
    // Rank-revealing QR: a z dimension the encoder left constant makes x rank-deficient.
    const Eigen::VectorXd w = x.colPivHouseholderQr().solve(target);
    for (Eigen::Index i = f; i < n; i += folds) {
      const double prediction = w[0] + z.row(i).dot(w.tail(z.cols()));
      sse += (y[i] - prediction) * (y[i] - prediction);
    }
  }
  return 1 - sse / sst;
}

}  // namespace

double EmbeddingStats::within_fraction() const {
  return total_variance > 0 ? within_point_variance / total_variance : kNaN;
}

double rank_correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() != b.size())
    throw Error(fmt::format("rank_correlation: samples of {} and {} values", a.size(), b.size()));
  if (a.size() < 2)
    return kNaN;
  return pearson(average_ranks(a), average_ranks(b));
}

EmbeddingStats embedding_stats(const Eigen::MatrixXd& contexts, const Eigen::MatrixXd& latents,
                               const std::vector<int>& point_of_row,
                               const std::vector<std::string>& feature_names, int folds) {
  const Eigen::Index n = latents.rows();
  if (contexts.rows() != n || static_cast<Eigen::Index>(point_of_row.size()) != n) {
    throw Error(fmt::format("embedding_stats: {} latent rows, {} context rows, {} point ids", n,
                            contexts.rows(), point_of_row.size()));
  }
  if (static_cast<Eigen::Index>(feature_names.size()) != contexts.cols()) {
    throw Error(fmt::format("embedding_stats: {} context columns, {} feature names",
                            contexts.cols(), feature_names.size()));
  }
  EmbeddingStats stats;
  stats.rows = static_cast<int>(n);
  stats.latent_dim = static_cast<int>(latents.cols());
  stats.folds = folds;
  if (n == 0)
    return stats;

  // z's spread: between the grid points' clusters and within them.
  const Eigen::RowVectorXd mean = latents.colwise().mean();
  const Eigen::MatrixXd centered = latents.rowwise() - mean;
  stats.total_variance = centered.squaredNorm() / static_cast<double>(n);
  const int points = *std::max_element(point_of_row.begin(), point_of_row.end()) + 1;
  std::vector<Eigen::Index> count(static_cast<std::size_t>(points), 0);
  Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(points, latents.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    const int p = point_of_row[static_cast<std::size_t>(i)];
    if (p < 0)
      throw Error(fmt::format("embedding_stats: row {} has point id {}", i, p));
    sums.row(p) += latents.row(i);
    ++count[static_cast<std::size_t>(p)];
  }
  // The squared distances of each row to its point's mean, summed per point (one pass).
  std::vector<double> squares(static_cast<std::size_t>(points), 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto p = static_cast<std::size_t>(point_of_row[static_cast<std::size_t>(i)]);
    const auto size = static_cast<double>(count[p]);
    squares[p] += (latents.row(i) - sums.row(static_cast<Eigen::Index>(p)) / size).squaredNorm();
  }
  double within = 0;
  int occupied = 0;
  for (int p = 0; p < points; ++p) {
    if (count[static_cast<std::size_t>(p)] == 0)
      continue;
    within += squares[static_cast<std::size_t>(p)] /
              static_cast<double>(count[static_cast<std::size_t>(p)]);
    ++occupied;
  }
  stats.points = occupied;
  stats.within_point_variance = within / occupied;

  // z's first principal component (the top right singular vector of the centered rows).
  Eigen::VectorXd pc1_scores = Eigen::VectorXd::Zero(n);
  if (stats.total_variance > 0) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centered, Eigen::ComputeThinV);
    pc1_scores = centered * svd.matrixV().col(0);
  }
  for (Eigen::Index j = 0; j < contexts.cols(); ++j) {
    const Eigen::VectorXd feature = contexts.col(j);
    FeatureProbe probe;
    probe.feature = feature_names[static_cast<std::size_t>(j)];
    probe.probe_r2 = cross_validated_r2(latents, feature, folds);
    probe.pc1_rank_correlation =
        stats.total_variance > 0 ? std::abs(rank_correlation(feature, pc1_scores)) : kNaN;
    stats.features.push_back(probe);
  }
  return stats;
}

std::string embedding_stats_json(const EmbeddingStats& stats, const std::string& grid) {
  std::string features;
  for (const FeatureProbe& f : stats.features) {
    features += fmt::format("{}\n    {}: {{\"probe_r2\": {}, \"pc1_rank_correlation\": {}}}",
                            features.empty() ? "" : ",", json_string(f.feature),
                            json_number(f.probe_r2, 6), json_number(f.pc1_rank_correlation, 6));
  }
  return fmt::format(
      "{{\n  \"grid\": {},\n  \"rows\": {},\n  \"points\": {},\n  \"latent_dim\": {},\n"
      "  \"folds\": {},\n  \"within_point_variance\": {},\n  \"total_variance\": {},\n"
      "  \"within_fraction\": {},\n  \"features\": {{{}\n  }}\n}}\n",
      json_string(grid), stats.rows, stats.points, stats.latent_dim, stats.folds,
      json_number(stats.within_point_variance, 6), json_number(stats.total_variance, 6),
      json_number(stats.within_fraction(), 6), features);
}

}  // namespace bcpo
