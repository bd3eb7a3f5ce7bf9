// GCC 12 warns inside its own AVX-512 intrinsics (their "undefined" pass-through operand; GCC bug
// 105593, fixed in 13) where Eigen's vectorized exp and log1p inline them, in double. Before any
// include: the pragma covers only the lines after it.
#if defined(__AVX512F__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include "bcpo/nn/distributions.hpp"

#include <numbers>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::nn {

namespace {

// 0.5 * log(2 * pi), in the working precision.
template <typename T>
constexpr T kHalfLog2Pi = static_cast<T>(0.918938533204672741780329736405617639861L);
template <typename T>
constexpr T kLog2 = std::numbers::ln2_v<T>;

template <typename A>
std::string shape_of(const A& a) {
  return std::to_string(a.rows()) + "x" + std::to_string(a.cols());
}

// Throws when `a` does not have the shape of `ref`.
template <typename A, typename R>
void require_shape(const A& a, const R& ref, const char* fn, const char* what,
                   const char* ref_what) {
  if (a.rows() != ref.rows() || a.cols() != ref.cols())
    throw Error(std::string(fn) + ": " + what + " is " + shape_of(a) + " but " + ref_what + " is " +
                shape_of(ref));
}

template <typename V, typename R>
void require_batch(const V& v, const R& ref, const char* fn, const char* what) {
  if (v.size() != ref.cols())
    throw Error(std::string(fn) + ": " + what + " has " + std::to_string(v.size()) +
                " entries for a batch of " + std::to_string(ref.cols()));
}

}  // namespace

template <typename T>
void standard_normal(Rng& rng, Eigen::Index rows, Eigen::Index cols, Matrix<T>& eps) {
  eps.resize(rows, cols);
  T* data = eps.data();
  for (Eigen::Index i = 0; i < eps.size(); ++i)
    data[i] = static_cast<T>(rng.normal());
}

template <typename T>
void gaussian_rsample(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& eps,
                      Matrix<T>& z) {
  require_shape(log_std, mean, "gaussian_rsample", "log_std", "mean");
  require_shape(eps, mean, "gaussian_rsample", "eps", "mean");
  z.resize(mean.rows(), mean.cols());
  z.array() = mean.array() + log_std.array().exp() * eps.array();
}

// log N(z | m, s) = sum_i -0.5 r_i^2 - log_std_i - 0.5 log(2 pi), r = (z - m) / s.
template <typename T>
void gaussian_log_prob(const Matrix<T>& z, const Matrix<T>& mean, const Matrix<T>& log_std,
                       Vector<T>& out) {
  require_shape(mean, z, "gaussian_log_prob", "mean", "z");
  require_shape(log_std, z, "gaussian_log_prob", "log_std", "z");
  const T constant = static_cast<T>(z.rows()) * kHalfLog2Pi<T>;
  out.resize(z.cols());
  for (Eigen::Index b = 0; b < z.cols(); ++b) {
    const auto ls = log_std.col(b).array();
    const auto r = (z.col(b).array() - mean.col(b).array()) * (-ls).exp();
    out(b) = -(T(0.5) * r.square() + ls).sum() - constant;
  }
}

// d/dz = -r / s, d/dmean = r / s, d/dlog_std = r^2 - 1.
template <typename T>
void gaussian_log_prob_backward(const Matrix<T>& z, const Matrix<T>& mean, const Matrix<T>& log_std,
                                const Vector<T>& grad_out, Matrix<T>& grad_z, Matrix<T>& grad_mean,
                                Matrix<T>& grad_log_std) {
  const char* fn = "gaussian_log_prob_backward";
  require_shape(mean, z, fn, "mean", "z");
  require_shape(log_std, z, fn, "log_std", "z");
  require_batch(grad_out, z, fn, "grad_out");
  grad_z.resize(z.rows(), z.cols());
  grad_mean.resize(z.rows(), z.cols());
  grad_log_std.resize(z.rows(), z.cols());
  for (Eigen::Index b = 0; b < z.cols(); ++b) {
    const auto inv_std = (-log_std.col(b).array()).exp();
    // r = (z - mean) / std, kept in grad_log_std's column while the others are written.
    auto r = grad_log_std.col(b).array();
    r = (z.col(b).array() - mean.col(b).array()) * inv_std;
    grad_mean.col(b).array() = grad_out(b) * r * inv_std;
    grad_z.col(b).array() = -grad_mean.col(b).array();
    r = grad_out(b) * (r.square() - T(1));
  }
}

// H = sum_i log_std_i + 0.5 (1 + log(2 pi)).
template <typename T>
void gaussian_entropy(const Matrix<T>& log_std, Vector<T>& out) {
  const T constant = static_cast<T>(log_std.rows()) * (T(0.5) + kHalfLog2Pi<T>);
  out.resize(log_std.cols());
  for (Eigen::Index b = 0; b < log_std.cols(); ++b)
    out(b) = log_std.col(b).sum() + constant;
}

template <typename T>
void gaussian_entropy_backward(const Matrix<T>& log_std, const Vector<T>& grad_out,
                               Matrix<T>& grad_log_std) {
  require_batch(grad_out, log_std, "gaussian_entropy_backward", "grad_out");
  grad_log_std.resize(log_std.rows(), log_std.cols());
  for (Eigen::Index b = 0; b < log_std.cols(); ++b)
    grad_log_std.col(b).setConstant(grad_out(b));
}

// KL(N(m, s) || N(0, 1)) = sum_i 0.5 (s^2 + m^2 - 1) - log_std.
template <typename T>
void kl_to_standard_normal(const Matrix<T>& mean, const Matrix<T>& log_std, Vector<T>& out) {
  require_shape(log_std, mean, "kl_to_standard_normal", "log_std", "mean");
  out.resize(mean.cols());
  for (Eigen::Index b = 0; b < mean.cols(); ++b) {
    const auto m = mean.col(b).array();
    const auto ls = log_std.col(b).array();
    out(b) = (T(0.5) * ((T(2) * ls).exp() + m.square() - T(1)) - ls).sum();
  }
}

// d/dmean = m, d/dlog_std = s^2 - 1.
template <typename T>
void kl_to_standard_normal_backward(const Matrix<T>& mean, const Matrix<T>& log_std,
                                    const Vector<T>& grad_out, Matrix<T>& grad_mean,
                                    Matrix<T>& grad_log_std) {
  const char* fn = "kl_to_standard_normal_backward";
  require_shape(log_std, mean, fn, "log_std", "mean");
  require_batch(grad_out, mean, fn, "grad_out");
  grad_mean.resize(mean.rows(), mean.cols());
  grad_log_std.resize(mean.rows(), mean.cols());
  for (Eigen::Index b = 0; b < mean.cols(); ++b) {
    grad_mean.col(b).noalias() = grad_out(b) * mean.col(b);
    grad_log_std.col(b).array() = grad_out(b) * ((T(2) * log_std.col(b).array()).exp() - T(1));
  }
}

// KL(p || q) = sum_i log_std_q - log_std_p + 0.5 (s_p^2 + (m_p - m_q)^2) / s_q^2 - 0.5, with the
// ratios formed in log space: s_p^2 / s_q^2 = exp(2 (log_std_p - log_std_q)).
template <typename T>
void kl_gaussians(const Matrix<T>& mean_p, const Matrix<T>& log_std_p, const Matrix<T>& mean_q,
                  const Matrix<T>& log_std_q, Vector<T>& out) {
  const char* fn = "kl_gaussians";
  require_shape(log_std_p, mean_p, fn, "log_std_p", "mean_p");
  require_shape(mean_q, mean_p, fn, "mean_q", "mean_p");
  require_shape(log_std_q, mean_p, fn, "log_std_q", "mean_p");
  out.resize(mean_p.cols());
  for (Eigen::Index b = 0; b < mean_p.cols(); ++b) {
    const auto lsp = log_std_p.col(b).array();
    const auto lsq = log_std_q.col(b).array();
    const auto diff = (mean_p.col(b).array() - mean_q.col(b).array()) * (-lsq).exp();
    out(b) = (lsq - lsp + T(0.5) * ((T(2) * (lsp - lsq)).exp() + diff.square() - T(1))).sum();
  }
}

// With ratio = s_p^2 / s_q^2 and delta = (m_p - m_q) / s_q^2:
// d/dm_p = delta, d/dm_q = -delta, d/dlog_std_p = ratio - 1,
// d/dlog_std_q = 1 - ratio - (m_p - m_q)^2 / s_q^2.
template <typename T>
void kl_gaussians_backward(const Matrix<T>& mean_p, const Matrix<T>& log_std_p,
                           const Matrix<T>& mean_q, const Matrix<T>& log_std_q,
                           const Vector<T>& grad_out, Matrix<T>& grad_mean_p,
                           Matrix<T>& grad_log_std_p, Matrix<T>& grad_mean_q,
                           Matrix<T>& grad_log_std_q) {
  const char* fn = "kl_gaussians_backward";
  require_shape(log_std_p, mean_p, fn, "log_std_p", "mean_p");
  require_shape(mean_q, mean_p, fn, "mean_q", "mean_p");
  require_shape(log_std_q, mean_p, fn, "log_std_q", "mean_p");
  require_batch(grad_out, mean_p, fn, "grad_out");
  const Eigen::Index d = mean_p.rows(), n = mean_p.cols();
  grad_mean_p.resize(d, n);
  grad_log_std_p.resize(d, n);
  grad_mean_q.resize(d, n);
  grad_log_std_q.resize(d, n);
  for (Eigen::Index b = 0; b < n; ++b) {
    const T g = grad_out(b);
    const auto lsp = log_std_p.col(b).array();
    const auto lsq = log_std_q.col(b).array();
    const auto inv_var_q = (T(-2) * lsq).exp();
    // diff = m_p - m_q, held in grad_mean_q's column until the end.
    auto diff = grad_mean_q.col(b).array();
    diff = mean_p.col(b).array() - mean_q.col(b).array();
    grad_mean_p.col(b).array() = g * diff * inv_var_q;
    grad_log_std_p.col(b).array() = g * ((T(2) * (lsp - lsq)).exp() - T(1));
    grad_log_std_q.col(b).array() = -grad_log_std_p.col(b).array() - g * diff.square() * inv_var_q;
    diff = -grad_mean_p.col(b).array();
  }
}

template <typename T>
void TanhGaussian<T>::forward(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& eps,
                              Matrix<T>& action, Vector<T>& log_prob) {
  const char* fn = "TanhGaussian::forward";
  require_shape(log_std, mean, fn, "log_std", "mean");
  require_shape(eps, mean, fn, "eps", "mean");
  const Eigen::Index d = mean.rows(), n = mean.cols();
  eps_.resize(d, n);
  std_.resize(d, n);
  u_.resize(d, n);
  action_.resize(d, n);
  eps_ = eps;
  std_.array() = log_std.array().exp();
  u_.array() = mean.array() + std_.array() * eps_.array();
  action_.array() = u_.array().tanh();
  // Whole-matrix expressions, so that a one-dimensional action (d = 1) is still a vector over the
  // batch for Eigen; `action` holds each term's elements until it takes the sample.
  action.resize(d, n);
  log_prob.resize(n);
  const T constant = static_cast<T>(d) * kHalfLog2Pi<T>;
  // log N(u | mean, std) with (u - mean) / std = eps exactly: -sum (0.5 eps^2 + log_std).
  action.array() = T(0.5) * eps_.array().square() + log_std.array();
  log_prob.transpose() = action.colwise().sum();
  log_prob.array() = -log_prob.array() - constant;
  // sum log(1 - tanh(u)^2) = sum 2 (log 2 - u - softplus(-2u)),
  // softplus(x) = log1p(exp(-|x|)) + max(x, 0).
  action.array() = kLog2<T> - u_.array() -
                   ((T(-2) * u_.array().abs()).exp().log1p() + (T(-2) * u_.array()).max(T(0)));
  log_prob.array() -= T(2) * action.colwise().sum().transpose().array();
  action = action_;
}

// dL/du = grad_action (1 - tanh(u)^2) + grad_log_prob * d(-log(1 - tanh(u)^2))/du, the latter
// being 2 tanh(u); 1 - tanh(u)^2 = 4 t / (1 + t)^2 with t = exp(-2|u|) (no cancellation).
// u = mean + std * eps gives du/dmean = 1 and du/dlog_std = std * eps; with eps fixed the Gaussian
// term -0.5 eps^2 - log_std adds nothing for mean and -1 for each log_std.
template <typename T>
void TanhGaussian<T>::backward(const Matrix<T>& grad_action, const Vector<T>& grad_log_prob,
                               Matrix<T>& grad_mean, Matrix<T>& grad_log_std) {
  const char* fn = "TanhGaussian::backward";
  require_shape(grad_action, u_, fn, "grad_action", "the forward sample");
  require_batch(grad_log_prob, u_, fn, "grad_log_prob");
  const Eigen::Index d = u_.rows(), n = u_.cols();
  grad_mean.resize(d, n);
  grad_log_std.resize(d, n);
  // Whole-matrix expressions (see forward); grad_mean holds t, then dL/du = dL/dmean.
  const auto glp = grad_log_prob.transpose().array();
  grad_mean.array() = (T(-2) * u_.array().abs()).exp();
  grad_mean.array() =
      grad_action.array() * (T(4) * grad_mean.array() / (T(1) + grad_mean.array()).square()) +
      action_.array().rowwise() * (T(2) * glp);
  grad_log_std.array() = (grad_mean.array() * std_.array() * eps_.array()).rowwise() - glp;
}

// Explicit instantiations: float for training, double for the reference checks.
template void standard_normal<float>(Rng&, Eigen::Index, Eigen::Index, Matrix<float>&);
template void gaussian_rsample<float>(const Matrix<float>&, const Matrix<float>&,
                                      const Matrix<float>&, Matrix<float>&);
template void gaussian_log_prob<float>(const Matrix<float>&, const Matrix<float>&,
                                       const Matrix<float>&, Vector<float>&);
template void gaussian_log_prob_backward<float>(const Matrix<float>&, const Matrix<float>&,
                                                const Matrix<float>&, const Vector<float>&,
                                                Matrix<float>&, Matrix<float>&, Matrix<float>&);
template void gaussian_entropy<float>(const Matrix<float>&, Vector<float>&);
template void gaussian_entropy_backward<float>(const Matrix<float>&, const Vector<float>&,
                                               Matrix<float>&);
template void kl_to_standard_normal<float>(const Matrix<float>&, const Matrix<float>&,
                                           Vector<float>&);
template void kl_to_standard_normal_backward<float>(const Matrix<float>&, const Matrix<float>&,
                                                    const Vector<float>&, Matrix<float>&,
                                                    Matrix<float>&);
template void kl_gaussians<float>(const Matrix<float>&, const Matrix<float>&, const Matrix<float>&,
                                  const Matrix<float>&, Vector<float>&);
template void kl_gaussians_backward<float>(const Matrix<float>&, const Matrix<float>&,
                                           const Matrix<float>&, const Matrix<float>&,
                                           const Vector<float>&, Matrix<float>&, Matrix<float>&,
                                           Matrix<float>&, Matrix<float>&);
template class TanhGaussian<float>;

template void standard_normal<double>(Rng&, Eigen::Index, Eigen::Index, Matrix<double>&);
template void gaussian_rsample<double>(const Matrix<double>&, const Matrix<double>&,
                                       const Matrix<double>&, Matrix<double>&);
template void gaussian_log_prob<double>(const Matrix<double>&, const Matrix<double>&,
                                        const Matrix<double>&, Vector<double>&);
template void gaussian_log_prob_backward<double>(const Matrix<double>&, const Matrix<double>&,
                                                 const Matrix<double>&, const Vector<double>&,
                                                 Matrix<double>&, Matrix<double>&, Matrix<double>&);
template void gaussian_entropy<double>(const Matrix<double>&, Vector<double>&);
template void gaussian_entropy_backward<double>(const Matrix<double>&, const Vector<double>&,
                                                Matrix<double>&);
template void kl_to_standard_normal<double>(const Matrix<double>&, const Matrix<double>&,
                                            Vector<double>&);
template void kl_to_standard_normal_backward<double>(const Matrix<double>&, const Matrix<double>&,
                                                     const Vector<double>&, Matrix<double>&,
                                                     Matrix<double>&);
template void kl_gaussians<double>(const Matrix<double>&, const Matrix<double>&,
                                   const Matrix<double>&, const Matrix<double>&, Vector<double>&);
template void kl_gaussians_backward<double>(const Matrix<double>&, const Matrix<double>&,
                                            const Matrix<double>&, const Matrix<double>&,
                                            const Vector<double>&, Matrix<double>&, Matrix<double>&,
                                            Matrix<double>&, Matrix<double>&);
template class TanhGaussian<double>;

}  // namespace bcpo::nn
