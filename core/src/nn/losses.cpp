#include "bcpo/nn/losses.hpp"

#include <cmath>
#include <string>
#include <type_traits>

#include "bcpo/error.hpp"

namespace bcpo::nn {

namespace {

// 0.5 * log(2 * pi), in the working precision.
template <typename T>
constexpr T kHalfLog2Pi = static_cast<T>(0.918938533204672741780329736405617639861L);

template <typename A>
std::string shape_of(const A& a) {
  return std::to_string(a.rows()) + "x" + std::to_string(a.cols());
}

template <typename A, typename R>
void require_shape(const A& a, const R& ref, const char* fn, const char* what,
                   const char* ref_what) {
  if (a.rows() != ref.rows() || a.cols() != ref.cols())
    throw Error(std::string(fn) + ": " + what + " is " + shape_of(a) + " but " + ref_what + " is " +
                shape_of(ref));
}

// Checks the optional per-sample weights against the batch size.
template <typename T>
void require_weights(const Vector<T>* weights, Eigen::Index batch, const char* fn) {
  if (weights != nullptr && weights->size() != batch)
    throw Error(std::string(fn) + ": weights has " + std::to_string(weights->size()) +
                " entries for a batch of " + std::to_string(batch));
}

template <typename T>
T weight_of(const Vector<T>* weights, Eigen::Index b) {
  return weights != nullptr ? (*weights)(b) : T(1);
}

}  // namespace

// loss = (1/B) sum_b w_b sum_i (pred - target)^2 / d; grad = 2 w_b (pred - target) / (d B).
template <typename T>
T mse_loss(const Matrix<T>& pred, const Matrix<T>& target, Matrix<T>& grad_pred,
           const std::type_identity_t<Vector<T>>* weights) {
  require_shape(target, pred, "mse_loss", "target", "pred");
  require_weights(weights, pred.cols(), "mse_loss");
  const Eigen::Index d = pred.rows(), n = pred.cols();
  grad_pred.resize(d, n);
  if (n == 0 || d == 0) {
    grad_pred.setZero();
    return T(0);
  }
  const T inv_d = T(1) / static_cast<T>(d), inv_n = T(1) / static_cast<T>(n);
  T loss = T(0);
  for (Eigen::Index b = 0; b < n; ++b) {
    const T w = weight_of(weights, b);
    auto diff = grad_pred.col(b);
    diff.noalias() = pred.col(b) - target.col(b);
    loss += w * diff.squaredNorm();
    diff *= T(2) * w * inv_d * inv_n;
  }
  return loss * inv_d * inv_n;
}

// Elementwise h(x) = 0.5 x^2 for |x| <= delta, delta (|x| - 0.5 delta) beyond; h'(x) is x
// clamped to [-delta, delta]. Averaged like mse_loss.
template <typename T>
T huber_loss(const Matrix<T>& pred, const Matrix<T>& target, std::type_identity_t<T> delta,
             Matrix<T>& grad_pred, const std::type_identity_t<Vector<T>>* weights) {
  require_shape(target, pred, "huber_loss", "target", "pred");
  require_weights(weights, pred.cols(), "huber_loss");
  if (!(delta > T(0)))
    throw Error("huber_loss: delta must be > 0, got " + std::to_string(delta));
  const Eigen::Index d = pred.rows(), n = pred.cols();
  grad_pred.resize(d, n);
  if (n == 0 || d == 0) {
    grad_pred.setZero();
    return T(0);
  }
  const T inv_d = T(1) / static_cast<T>(d), inv_n = T(1) / static_cast<T>(n);
  T loss = T(0);
  for (Eigen::Index b = 0; b < n; ++b) {
    const T w = weight_of(weights, b);
    auto x = grad_pred.col(b).array();
    x = pred.col(b).array() - target.col(b).array();
    const auto ax = x.abs();
    const T term = (ax <= delta).select(T(0.5) * x.square(), delta * (ax - T(0.5) * delta)).sum();
    loss += w * term;
    x = (w * inv_d * inv_n) * x.min(delta).max(-delta);
  }
  return loss * inv_d * inv_n;
}

// -log N(target | mean, s) = sum_i 0.5 r^2 + log_std + 0.5 log(2 pi), r = (target - mean) / s;
// d/dmean = -r / s, d/dlog_std = 1 - r^2, each times w_b / B.
template <typename T>
T gaussian_nll_loss(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& target,
                    Matrix<T>& grad_mean, Matrix<T>& grad_log_std,
                    const std::type_identity_t<Vector<T>>* weights) {
  require_shape(log_std, mean, "gaussian_nll_loss", "log_std", "mean");
  require_shape(target, mean, "gaussian_nll_loss", "target", "mean");
  require_weights(weights, mean.cols(), "gaussian_nll_loss");
  const Eigen::Index d = mean.rows(), n = mean.cols();
  grad_mean.resize(d, n);
  grad_log_std.resize(d, n);
  if (n == 0)
    return T(0);
  const T inv_n = T(1) / static_cast<T>(n);
  const T constant = static_cast<T>(d) * kHalfLog2Pi<T>;
  T loss = T(0);
  for (Eigen::Index b = 0; b < n; ++b) {
    const T w = weight_of(weights, b);
    const auto ls = log_std.col(b).array();
    const auto inv_std = (-ls).exp();
    // r, held in grad_log_std's column until the end.
    auto r = grad_log_std.col(b).array();
    r = (target.col(b).array() - mean.col(b).array()) * inv_std;
    loss += w * ((T(0.5) * r.square() + ls).sum() + constant);
    const T scale = w * inv_n;
    grad_mean.col(b).array() = -scale * r * inv_std;
    r = scale * (T(1) - r.square());
  }
  return loss * inv_n;
}

// With St = S^T (column b holds row b of the logits, contiguous) and the cross-entropy gradient
// Gt = G^T, G_bj = (w_b / B) (softmax(S_b)_j - [j == b]):
// dL/d anchors = positives Gt / temperature, dL/d positives = anchors Gt^T / temperature.
template <typename T>
T info_nce_loss(const Matrix<T>& anchors, const Matrix<T>& positives,
                std::type_identity_t<T> temperature, Matrix<T>& grad_anchors,
                Matrix<T>& grad_positives, const std::type_identity_t<Vector<T>>* weights,
                std::type_identity_t<T>* accuracy, std::type_identity_t<Matrix<T>>* logits) {
  require_shape(positives, anchors, "info_nce_loss", "positives", "anchors");
  require_weights(weights, anchors.cols(), "info_nce_loss");
  if (!(temperature > T(0)))
    throw Error("info_nce_loss: temperature must be > 0, got " + std::to_string(temperature));
  const Eigen::Index d = anchors.rows(), n = anchors.cols();
  grad_anchors.resize(d, n);
  grad_positives.resize(d, n);
  if (logits != nullptr)
    logits->resize(n, n);
  if (n == 0) {
    if (accuracy != nullptr)
      *accuracy = T(0);
    return T(0);
  }

  // Per-thread work space, grown when needed and otherwise reused.
  thread_local Matrix<T> buffer;
  if (buffer.rows() < n || buffer.cols() < n)
    buffer.resize(n, n);
  auto st = buffer.topLeftCorner(n, n);

  const T inv_t = T(1) / temperature;
  st.noalias() = (inv_t * positives.transpose()) * anchors;  // st(j, b) = S(b, j)
  if (logits != nullptr)
    logits->noalias() = st.transpose();

  const T inv_n = T(1) / static_cast<T>(n);
  T loss = T(0);
  Eigen::Index correct = 0;
  for (Eigen::Index b = 0; b < n; ++b) {
    auto s = st.col(b);
    const T positive_logit = s(b);
    Eigen::Index arg = 0;
    const T max = s.maxCoeff(&arg);
    if (arg == b)
      ++correct;
    // log-sum-exp with the max subtracted: s becomes exp(S_b - max), then the weighted softmax
    // minus the one-hot target, i.e. row b of G.
    s.array() = (s.array() - max).exp();
    const T sum = s.sum();
    const T w = weight_of(weights, b);
    loss += w * (max + std::log(sum) - positive_logit);
    s *= w * inv_n / sum;
    s(b) -= w * inv_n;
  }
  grad_anchors.noalias() = (inv_t * positives) * st;
  grad_positives.noalias() = (inv_t * anchors) * st.transpose();
  if (accuracy != nullptr)
    *accuracy = static_cast<T>(correct) * inv_n;
  return loss * inv_n;
}

// Explicit instantiations: float for training, double for the reference checks.
template float mse_loss<float>(const Matrix<float>&, const Matrix<float>&, Matrix<float>&,
                               const Vector<float>*);
template float huber_loss<float>(const Matrix<float>&, const Matrix<float>&, float, Matrix<float>&,
                                 const Vector<float>*);
template float gaussian_nll_loss<float>(const Matrix<float>&, const Matrix<float>&,
                                        const Matrix<float>&, Matrix<float>&, Matrix<float>&,
                                        const Vector<float>*);
template float info_nce_loss<float>(const Matrix<float>&, const Matrix<float>&, float,
                                    Matrix<float>&, Matrix<float>&, const Vector<float>*, float*,
                                    Matrix<float>*);

template double mse_loss<double>(const Matrix<double>&, const Matrix<double>&, Matrix<double>&,
                                 const Vector<double>*);
template double huber_loss<double>(const Matrix<double>&, const Matrix<double>&, double,
                                   Matrix<double>&, const Vector<double>*);
template double gaussian_nll_loss<double>(const Matrix<double>&, const Matrix<double>&,
                                          const Matrix<double>&, Matrix<double>&, Matrix<double>&,
                                          const Vector<double>*);
template double info_nce_loss<double>(const Matrix<double>&, const Matrix<double>&, double,
                                      Matrix<double>&, Matrix<double>&, const Vector<double>*,
                                      double*, Matrix<double>*);

}  // namespace bcpo::nn
