#pragma once
// Gaussian distributions with their gradients, batched (one column per sample, d x B inputs).
// Each function writes gradients with respect to its inputs of a per-sample upstream gradient
// `grad_out` (1 x B, or B): dL/d(input) = grad_out[b] * d(value[b])/d(input). Output matrices are
// resized when needed (no allocation when they already have the right shape).
#include "bcpo/nn/tensor.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::nn {

// Fills `eps` (rows x cols) with standard normals from `rng`.
template <typename T>
void standard_normal(Rng& rng, Eigen::Index rows, Eigen::Index cols, Matrix<T>& eps);

// Diagonal Gaussian N(mean, diag(exp(log_std)^2)).
// z = mean + exp(log_std) * eps (reparameterized sample).
template <typename T>
void gaussian_rsample(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& eps,
                      Matrix<T>& z);

// log N(z | mean, std) summed over dimensions: out (B). Gradients w.r.t. z, mean, log_std.
template <typename T>
void gaussian_log_prob(const Matrix<T>& z, const Matrix<T>& mean, const Matrix<T>& log_std,
                       Vector<T>& out);
template <typename T>
void gaussian_log_prob_backward(const Matrix<T>& z, const Matrix<T>& mean, const Matrix<T>& log_std,
                                const Vector<T>& grad_out, Matrix<T>& grad_z, Matrix<T>& grad_mean,
                                Matrix<T>& grad_log_std);

// Entropy summed over dimensions: out (B); depends on log_std only.
template <typename T>
void gaussian_entropy(const Matrix<T>& log_std, Vector<T>& out);
template <typename T>
void gaussian_entropy_backward(const Matrix<T>& log_std, const Vector<T>& grad_out,
                               Matrix<T>& grad_log_std);

// KL(N(mean, std) || N(0, I)) summed over dimensions: out (B).
template <typename T>
void kl_to_standard_normal(const Matrix<T>& mean, const Matrix<T>& log_std, Vector<T>& out);
template <typename T>
void kl_to_standard_normal_backward(const Matrix<T>& mean, const Matrix<T>& log_std,
                                    const Vector<T>& grad_out, Matrix<T>& grad_mean,
                                    Matrix<T>& grad_log_std);

// KL(N(mean_p, std_p) || N(mean_q, std_q)) summed over dimensions: out (B).
template <typename T>
void kl_gaussians(const Matrix<T>& mean_p, const Matrix<T>& log_std_p, const Matrix<T>& mean_q,
                  const Matrix<T>& log_std_q, Vector<T>& out);
template <typename T>
void kl_gaussians_backward(const Matrix<T>& mean_p, const Matrix<T>& log_std_p,
                           const Matrix<T>& mean_q, const Matrix<T>& log_std_q,
                           const Vector<T>& grad_out, Matrix<T>& grad_mean_p,
                           Matrix<T>& grad_log_std_p, Matrix<T>& grad_mean_q,
                           Matrix<T>& grad_log_std_q);

// Tanh-squashed Gaussian (SAC's policy): u = mean + std * eps, action = tanh(u),
// log_prob = log N(u | mean, std) - sum log(1 - tanh(u)^2), the change-of-variables correction
// computed stably as 2 * (log 2 - u - softplus(-2u)). forward() caches what backward() needs.
template <typename T>
class TanhGaussian {
 public:
  // mean, log_std, eps: d x B. Writes action (d x B, none of the inputs) and log_prob (B).
  void forward(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& eps,
               Matrix<T>& action, Vector<T>& log_prob);
  // Given dL/d(action) (d x B) and dL/d(log_prob) (B), writes dL/d(mean) and dL/d(log_std)
  // through the reparameterization (the sample moves with mean and log_std; eps is fixed).
  void backward(const Matrix<T>& grad_action, const Vector<T>& grad_log_prob, Matrix<T>& grad_mean,
                Matrix<T>& grad_log_std);

 private:
  Matrix<T> eps_, std_, u_, action_;
};

}  // namespace bcpo::nn
