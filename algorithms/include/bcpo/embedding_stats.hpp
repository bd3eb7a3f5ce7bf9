#pragma once
// How much a learned latent z says about the context it was inferred in (`bcpo embed`): the
// questions "is z informative about kappa?" and "does z order the masses?" as numbers.
//
// - probe_r2: a linear least-squares probe of one context feature from z (with an intercept),
//   fitted and scored by k-fold cross-validation over the rows (row i in fold i mod k): the
//   held-out R^2 = 1 - SSE / SST. 1 is a perfect linear read-out, 0 no better than the mean,
//   below 0 worse. NaN when the feature does not vary or there are too few rows for the folds.
// - pc1_rank_correlation: |Spearman's rho| between the feature and z's first principal
//   component (the sign of a component is arbitrary): 1 when z's main axis orders the contexts.
// - within_point_variance / total_variance: the mean over grid points of the trace of z's
//   covariance at that point, against the trace over all rows; their ratio (within_fraction) is
//   the share of z's spread that is noise around each context's cluster rather than between
//   contexts (the seed's "intra-cluster variance").
#include <string>
#include <vector>

#include <Eigen/Core>

namespace bcpo {

struct FeatureProbe {
  std::string feature;
  double probe_r2 = 0;
  double pc1_rank_correlation = 0;
};

struct EmbeddingStats {
  int rows = 0, points = 0, latent_dim = 0, folds = 0;
  std::vector<FeatureProbe> features;
  double within_point_variance = 0;
  double total_variance = 0;
  double within_fraction() const;  // NaN when z does not vary
};

// `contexts` is rows x features, `latents` rows x latent_dim, `point_of_row[i]` the grid point
// row i was inferred at (0-based). Throws bcpo::Error on inconsistent sizes.
EmbeddingStats embedding_stats(const Eigen::MatrixXd& contexts, const Eigen::MatrixXd& latents,
                               const std::vector<int>& point_of_row,
                               const std::vector<std::string>& feature_names, int folds = 5);

// Spearman's rank correlation of two equally long samples (average ranks for ties); NaN when
// either is constant.
double rank_correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

// The JSON object RUN_DIR/embedding_summary.json holds (`grid` names the grid it was cut from).
std::string embedding_stats_json(const EmbeddingStats& stats, const std::string& grid);

}  // namespace bcpo
