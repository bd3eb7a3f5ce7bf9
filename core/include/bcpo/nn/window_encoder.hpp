#pragma once
// Pieces shared by the bottleneck encoders (kl, infonce): the window network q(z | O_k), an MLP
// from the flattened window and its mask to (mu, log sigma) with log sigma softly bounded; the
// batch checks; a decoder-free estimate of I(C; Z) over context bins; and checked loading of
// Adam states. Header-only: each plugin compiles its own copy.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "bcpo/batch.hpp"
#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/nn/tensor.hpp"

namespace bcpo::nn {

// Soft bounds of the encoder's log sigma: lo + (hi - lo)(tanh(x) + 1)/2.
inline constexpr float kEncoderLogStdMin = -10.0f;
inline constexpr float kEncoderLogStdMax = 2.0f;

// Keys every window encoder accepts: latent_dim, window, lr, max_grad_norm and the trunk's
// hidden/norm/activation (the paper's [512, 512, 128], LayerNorm, GeLU).
inline void declare_window_encoder_keys(ConfigSchema& s) {
  s.integer("latent_dim", 2, "size of z").at_least(1).at_most(4096);
  s.integer("window", 10, "k, the number of first steps of an episode the encoder reads")
      .at_least(1)
      .at_most(100000);
  s.number("lr", 3e-4, "learning rate (Adam) of every network of the encoder").greater_than(0);
  // Read by the trainer, not the encoder: it rebuilds the encoder with a longer window.
  s.boolean("auto_window", false,
            "trainer: double k (up to max_window) when the I(C;Z) estimate stays below the "
            "Fano bound");
  s.integer("max_window", 40, "trainer: the largest k auto_window may reach").at_least(1);
  s.integer("window_start", 0,
            "trainer: O_k starts this many steps after the reset (the policy acts on the empty "
            "window's z until then), to skip a reset transient that looks the same in every "
            "context")
      .at_least(0)
      .at_most(100000);
  s.number("max_grad_norm", 0.0, "clip the global gradient norm (0: off)").at_least(0);
  declare_mlp_keys(s, "", {512, 512, 128}, Norm::layernorm, Activation::gelu, "encoder trunk");
}

struct WindowEncoderOptions {
  int latent_dim = 2;
  int window = 10;
  double lr = 3e-4;
  double max_grad_norm = 0.0;
  MlpSpec trunk;  // input/output sizes are filled in by the encoder
};

inline WindowEncoderOptions window_encoder_options(const ConfigSection& c) {
  WindowEncoderOptions o;
  o.latent_dim = static_cast<int>(c.integer("latent_dim"));
  o.window = static_cast<int>(c.integer("window"));
  o.lr = c.number("lr");
  o.max_grad_norm = c.number("max_grad_norm");
  o.trunk = MlpSpec::from_config(c, "", 1, 1);
  return o;
}

// q(z | O_k): [steps; mask] -> trunk -> head (mu, pre log sigma).
class WindowNetwork {
 public:
  WindowNetwork(const WindowEncoderOptions& o, int obs_dim, int act_dim, Rng& rng,
                const std::string& who)
      : who_(who),
        obs_dim_(obs_dim),
        act_dim_(act_dim),
        latent_(o.latent_dim),
        window_(o.window),
        mlp_(sized(o.trunk, obs_dim, act_dim, o.latent_dim, o.window, who), rng, "encoder") {}

  int latent_dim() const { return latent_; }
  int window() const { return window_; }
  Eigen::Index step_rows() const {
    return static_cast<Eigen::Index>(window_) * (2 * obs_dim_ + act_dim_);
  }
  Mlp<float>& mlp() { return mlp_; }

  // Throws naming `what` when the window batch does not fit this encoder.
  void check(const WindowBatch& w, const char* what, Eigen::Index expected_cols = -1) const {
    const Eigen::Index n = w.steps.cols();
    if (w.steps.rows() != step_rows() || w.mask.rows() != window_ || w.mask.cols() != n ||
        (expected_cols >= 0 && n != expected_cols)) {
      throw Error(
          who_ + ": " + what + " have the wrong shapes (steps " + std::to_string(w.steps.rows()) +
          "x" + std::to_string(n) + ", mask " + std::to_string(w.mask.rows()) + "x" +
          std::to_string(w.mask.cols()) + "; expected " + std::to_string(step_rows()) + " and " +
          std::to_string(window_) + " rows" +
          (expected_cols >= 0 ? ", " + std::to_string(expected_cols) + " columns" : "") + ")");
    }
  }

  // Writes [steps; mask] of `w` into columns [col, col + B) of `input` (already sized).
  void fill_input(const WindowBatch& w, Matrix<float>& input, Eigen::Index col) const {
    const Eigen::Index n = w.steps.cols();
    input.block(0, col, step_rows(), n) = w.steps;
    input.block(step_rows(), col, window_, n) = w.mask;
  }
  Eigen::Index input_rows() const { return step_rows() + window_; }

  // No caches; writes mean and log std (latent x B). Allocates only when B changes.
  void infer(const WindowBatch& w, Matrix<float>& mean, Matrix<float>& log_std) {
    infer_input_.resize(input_rows(), w.steps.cols());
    fill_input(w, infer_input_, 0);
    mlp_.infer(infer_input_, infer_head_);
    split(infer_head_, mean, log_std);
  }

  // Forward with caches for backward; `input` must stay alive until backward.
  void forward(const Matrix<float>& input, Matrix<float>& mean, Matrix<float>& log_std) {
    const Matrix<float>& head = mlp_.forward(input);
    pre_log_std_ = head.bottomRows(latent_);
    split(head, mean, log_std);
  }
  // Accumulates parameter gradients from dL/dmean and dL/dlog_std.
  void backward(const Matrix<float>& grad_mean, const Matrix<float>& grad_log_std) {
    grad_head_.resize(2 * latent_, grad_mean.cols());
    grad_head_.topRows(latent_) = grad_mean;
    grad_head_.bottomRows(latent_).array() = grad_log_std.array() * 0.5f *
                                             (kEncoderLogStdMax - kEncoderLogStdMin) *
                                             (1.0f - pre_log_std_.array().tanh().square());
    mlp_.backward(grad_head_, {.need_input_grad = false});
  }

 private:
  static MlpSpec sized(MlpSpec spec, int obs, int act, int latent, int window,
                       const std::string& who) {
    if (obs < 1 || act < 0 || latent < 1 || window < 1) {
      throw Error(who + ": bad sizes (observation " + std::to_string(obs) + ", action " +
                  std::to_string(act) + ", latent " + std::to_string(latent) + ", window " +
                  std::to_string(window) + ")");
    }
    spec.input_dim = static_cast<Eigen::Index>(window) * (2 * obs + act + 1);
    spec.output_dim = 2 * latent;
    return spec;
  }
  void split(const Matrix<float>& head, Matrix<float>& mean, Matrix<float>& log_std) const {
    mean.resize(latent_, head.cols());
    log_std.resize(latent_, head.cols());
    mean = head.topRows(latent_);
    log_std.array() = kEncoderLogStdMin + 0.5f * (kEncoderLogStdMax - kEncoderLogStdMin) *
                                              (head.bottomRows(latent_).array().tanh() + 1.0f);
  }

  std::string who_;
  int obs_dim_, act_dim_, latent_, window_;
  Mlp<float> mlp_;
  Matrix<float> infer_input_, infer_head_, pre_log_std_, grad_head_;
};

// Checks the per-sample fields of an encoder batch that every window encoder reads.
inline void check_encoder_batch_common(const EncoderBatch& b, const std::string& who) {
  const Eigen::Index n = b.size();
  if (n < 1)
    throw Error(who + ": update() got an empty batch");
  if (b.weights.size() != n || b.context_bins.size() != n || b.num_bins < 1) {
    throw Error(who + ": update() batch has " + std::to_string(n) + " windows but " +
                std::to_string(b.weights.size()) + " weights, " +
                std::to_string(b.context_bins.size()) + " context bins (num_bins " +
                std::to_string(b.num_bins) + ")");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (b.context_bins[i] < 0 || b.context_bins[i] >= b.num_bins) {
      throw Error(who + ": update() sample " + std::to_string(i) + " has context bin " +
                  std::to_string(b.context_bins[i]) + ", outside 0.." +
                  std::to_string(b.num_bins - 1));
    }
  }
}

// Decoder-free estimate of I(C; Z) over the batch's context bins, from the encoder means.
// A Gaussian class-conditional classifier with shared isotropic variance: centroids m_j = batch
// mean of mu per bin, s^2 = pooled within-bin variance per dimension, priors p_j = the bins'
// frequencies in the batch, p(j | mu) = softmax_j(log p_j - ||mu - m_j||^2 / (2 s^2)). Then
// I_hat = H(C_bins) - CE (Barber-Agakov), CE the mean cross-entropy at the true bin, clipped to
// [0, H]; with uniform bins H = log N. In-sample (centroids fit on the same batch), so slightly
// optimistic. accuracy = fraction whose nearest centroid is their own bin.
struct CentroidEstimate {
  double mi = 0.0;
  double accuracy = 0.0;
};

class CentroidMiEstimator {
 public:
  CentroidEstimate operator()(const Matrix<float>& mu, const Eigen::VectorXi& bins, int num_bins) {
    const Eigen::Index d = mu.rows(), n = mu.cols();
    CentroidEstimate out;
    if (n == 0 || d == 0 || num_bins < 1)
      return out;
    centroids_.setZero(d, num_bins);
    counts_.setZero(num_bins);
    for (Eigen::Index b = 0; b < n; ++b) {
      centroids_.col(bins[b]) += mu.col(b).cast<double>();
      counts_[bins[b]] += 1.0;
    }
    int present = 0;
    double entropy = 0.0;
    for (int j = 0; j < num_bins; ++j) {
      if (counts_[j] > 0) {
        ++present;
        centroids_.col(j) /= counts_[j];
        const double p = counts_[j] / static_cast<double>(n);
        entropy -= p * std::log(p);
      }
    }
    double within = 0.0;
    for (Eigen::Index b = 0; b < n; ++b)
      within += (mu.col(b).cast<double>() - centroids_.col(bins[b])).squaredNorm();
    const double dof = static_cast<double>(std::max<Eigen::Index>(n - present, 1));
    double s2 = within / (dof * static_cast<double>(d));
    double scale = 0.0;  // floor relative to the spread of the means
    for (Eigen::Index b = 0; b < n; ++b)
      scale = std::max(scale, mu.col(b).cast<double>().squaredNorm());
    s2 = std::max(s2, 1e-12 * std::max(scale, 1e-30));
    double ce = 0.0;
    Eigen::Index correct = 0;
    logits_.resize(num_bins);
    for (Eigen::Index b = 0; b < n; ++b) {
      double best_dist = std::numeric_limits<double>::infinity();
      int nearest = -1;
      double max_logit = -std::numeric_limits<double>::infinity();
      for (int j = 0; j < num_bins; ++j) {
        if (counts_[j] <= 0) {
          logits_[j] = -std::numeric_limits<double>::infinity();
          continue;
        }
        const double dist = (mu.col(b).cast<double>() - centroids_.col(j)).squaredNorm();
        if (dist < best_dist) {
          best_dist = dist;
          nearest = j;
        }
        logits_[j] = std::log(counts_[j] / static_cast<double>(n)) - dist / (2.0 * s2);
        max_logit = std::max(max_logit, logits_[j]);
      }
      double sum = 0.0;
      for (int j = 0; j < num_bins; ++j) {
        if (counts_[j] > 0)
          sum += std::exp(logits_[j] - max_logit);
      }
      ce += max_logit + std::log(sum) - logits_[bins[b]];
      if (nearest == bins[b])
        ++correct;
    }
    ce /= static_cast<double>(n);
    out.mi = std::clamp(entropy - ce, 0.0, entropy);
    out.accuracy = static_cast<double>(correct) / static_cast<double>(n);
    return out;
  }

 private:
  Eigen::MatrixXd centroids_;
  Eigen::VectorXd counts_, logits_;
};

// L2 normalisation of each column (norms floored at 1e-6) and its backward pass.
inline void normalize_columns(const Matrix<float>& v, Matrix<float>& u, Vector<float>& norms) {
  norms.resize(v.cols());
  u.resize(v.rows(), v.cols());
  for (Eigen::Index b = 0; b < v.cols(); ++b) {
    norms[b] = std::max(v.col(b).norm(), 1e-6f);
    u.col(b) = v.col(b) / norms[b];
  }
}
// dL/dv = (g - u (u . g)) / ||v||.
inline void normalize_columns_backward(const Matrix<float>& u, const Vector<float>& norms,
                                       const Matrix<float>& grad_u, Matrix<float>& grad_v) {
  grad_v.resize(u.rows(), u.cols());
  for (Eigen::Index b = 0; b < u.cols(); ++b) {
    const float dot = u.col(b).dot(grad_u.col(b));
    grad_v.col(b) = (grad_u.col(b) - dot * u.col(b)) / norms[b];
  }
}

}  // namespace bcpo::nn
