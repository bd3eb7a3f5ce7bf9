#include "bcpo/nn/layers.hpp"

#include <cmath>
#include <numbers>

#include <unsupported/Eigen/SpecialFunctions>

#include "bcpo/error.hpp"

namespace bcpo::nn {

const char* to_string(Activation a) {
  switch (a) {
    case Activation::identity:
      return "identity";
    case Activation::relu:
      return "relu";
    case Activation::tanh:
      return "tanh";
    case Activation::gelu:
      return "gelu";
  }
  return "?";
}

Activation parse_activation(std::string_view name) {
  for (auto a : {Activation::identity, Activation::relu, Activation::tanh, Activation::gelu}) {
    if (name == to_string(a))
      return a;
  }
  throw Error("unknown activation '" + std::string(name) +
              "'; valid activations: identity, relu, tanh, gelu");
}

namespace {
// Uniform in [-bound, bound], drawn entry by entry in column-major order from the run's Rng.
template <typename T>
void uniform_fill(Matrix<T>& m, double bound, Rng& rng) {
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    m.data()[i] = static_cast<T>(rng.uniform(-bound, bound));
  }
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// Linear

namespace {
constexpr double kSqrtHalf = std::numbers::sqrt2 / 2;
constexpr double kInvSqrt2Pi = 0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2;

// y = act(x), elementwise; x and y may be the same matrix.
template <typename T, typename In, typename Out>
void apply_activation(Activation kind, const In& x, Out&& y) {
  switch (kind) {
    case Activation::identity:
      y = x;
      break;
    case Activation::relu:
      y = x.max(T(0));
      break;
    case Activation::tanh:
      y = x.tanh();
      break;
    case Activation::gelu:
      y = T(0.5) * x * (T(1) + (x * T(kSqrtHalf)).erf());
      break;
  }
}
}  // namespace

template <typename T>
Linear<T>::Linear(Eigen::Index in_dim, Eigen::Index out_dim, Rng& rng, const std::string& name,
                  Activation fused)
    : fused_(fused) {
  if (in_dim < 1 || out_dim < 1) {
    throw Error(name + ": a linear layer needs positive sizes, got " + std::to_string(in_dim) +
                " -> " + std::to_string(out_dim));
  }
  weight_.name = name + ".weight";
  bias_.name = name + ".bias";
  weight_.value.resize(out_dim, in_dim);
  bias_.value.resize(out_dim, 1);
  const double bound = 1.0 / std::sqrt(static_cast<double>(in_dim));
  uniform_fill(weight_.value, bound, rng);
  uniform_fill(bias_.value, bound, rng);
  weight_.grad = Matrix<T>::Zero(out_dim, in_dim);
  bias_.grad = Matrix<T>::Zero(out_dim, 1);
}

template <typename T>
const Matrix<T>& Linear<T>::forward(const Matrix<T>& x) {
  input_ = &x;
  output_.resize(out_dim(), x.cols());
  output_.noalias() = weight_.value * x;
  if (fused_ == Activation::gelu) {
    pre_activation_.resize(out_dim(), x.cols());
    pre_activation_ = output_.colwise() + bias_.value.col(0);
    apply_activation<T>(fused_, pre_activation_.array(), output_.array());
  } else if (fused_ == Activation::identity) {
    output_.colwise() += bias_.value.col(0);
  } else {
    for (Eigen::Index b = 0; b < output_.cols(); ++b) {
      auto column = output_.col(b).array();
      apply_activation<T>(fused_, column + bias_.value.col(0).array(), column);
    }
  }
  return output_;
}

template <typename T>
const Matrix<T>& Linear<T>::backward(const Matrix<T>& grad_out, const BackwardOptions& options) {
  const Matrix<T>* g = &grad_out;
  if (fused_ != Activation::identity) {
    // Through the activation first: dL/d(Wx + b).
    grad_output_.resize(grad_out.rows(), grad_out.cols());
    const auto go = grad_out.array();
    switch (fused_) {
      case Activation::relu:
        grad_output_.array() = (output_.array() > T(0)).select(go, T(0));
        break;
      case Activation::tanh:
        grad_output_.array() = go * (T(1) - output_.array().square());
        break;
      case Activation::gelu: {
        const auto z = pre_activation_.array();
        grad_output_.array() = go * (T(0.5) * (T(1) + (z * T(kSqrtHalf)).erf()) +
                                     z * T(kInvSqrt2Pi) * (T(-0.5) * z.square()).exp());
        break;
      }
      case Activation::identity:
        break;
    }
    g = &grad_output_;
  }
  if (options.accumulate_param_grads) {
    weight_.grad.noalias() += *g * input_->transpose();
    bias_.grad.col(0).noalias() += g->rowwise().sum();
  }
  if (options.need_input_grad) {
    grad_input_.resize(in_dim(), g->cols());
    grad_input_.noalias() = weight_.value.transpose() * *g;
  }
  return grad_input_;
}

template <typename T>
void Linear<T>::infer(const Matrix<T>& x, Matrix<T>& y) const {
  y.resize(out_dim(), x.cols());
  y.noalias() = weight_.value * x;
  for (Eigen::Index b = 0; b < y.cols(); ++b) {
    auto column = y.col(b).array();
    apply_activation<T>(fused_, column + bias_.value.col(0).array(), column);
  }
}

template <typename T>
std::string Linear<T>::describe() const {
  return "Linear(" + std::to_string(in_dim()) + " -> " + std::to_string(out_dim()) +
         (fused_ == Activation::identity ? "" : std::string(", ") + to_string(fused_)) + ")";
}

// ---------------------------------------------------------------------------------------------
// LayerNorm

template <typename T>
LayerNorm<T>::LayerNorm(Eigen::Index dim, const std::string& name, T eps) : eps_(eps) {
  if (dim < 1)
    throw Error(name + ": LayerNorm needs a positive size");
  gain_.name = name + ".gain";
  bias_.name = name + ".bias";
  gain_.value = Matrix<T>::Ones(dim, 1);
  bias_.value = Matrix<T>::Zero(dim, 1);
  gain_.grad = Matrix<T>::Zero(dim, 1);
  bias_.grad = Matrix<T>::Zero(dim, 1);
}

template <typename T>
const Matrix<T>& LayerNorm<T>::forward(const Matrix<T>& x) {
  const Eigen::Index n = x.rows();
  const Eigen::Index batch = x.cols();
  normalized_.resize(n, batch);
  inv_std_.resize(batch);
  output_.resize(n, batch);
  const T inv_n = T(1) / static_cast<T>(n);
  for (Eigen::Index b = 0; b < batch; ++b) {
    const auto column = x.col(b).array();
    const T mean = column.sum() * inv_n;
    const T var = (column - mean).square().sum() * inv_n;
    const T inv_std = T(1) / std::sqrt(var + eps_);
    inv_std_[b] = inv_std;
    normalized_.col(b).array() = (column - mean) * inv_std;
    output_.col(b).array() =
        normalized_.col(b).array() * gain_.value.col(0).array() + bias_.value.col(0).array();
  }
  return output_;
}

template <typename T>
const Matrix<T>& LayerNorm<T>::backward(const Matrix<T>& grad_out, const BackwardOptions& options) {
  const Eigen::Index n = grad_out.rows();
  const Eigen::Index batch = grad_out.cols();
  if (options.accumulate_param_grads) {
    for (Eigen::Index b = 0; b < batch; ++b) {
      gain_.grad.col(0).array() += grad_out.col(b).array() * normalized_.col(b).array();
    }
    bias_.grad.col(0).noalias() += grad_out.rowwise().sum();
  }
  if (options.need_input_grad) {
    grad_input_.resize(n, batch);
    grad_normalized_.resize(n, batch);
    const T inv_n = T(1) / static_cast<T>(n);
    for (Eigen::Index b = 0; b < batch; ++b) {
      auto g = grad_normalized_.col(b).array();
      g = grad_out.col(b).array() * gain_.value.col(0).array();
      const T sum_g = g.sum();
      const T sum_g_xhat = (g * normalized_.col(b).array()).sum();
      // dx = inv_std / n * (n g - sum(g) - xhat sum(g xhat))
      grad_input_.col(b).array() =
          inv_std_[b] * (g - inv_n * sum_g - normalized_.col(b).array() * (inv_n * sum_g_xhat));
    }
  }
  return grad_input_;
}

template <typename T>
void LayerNorm<T>::infer(const Matrix<T>& x, Matrix<T>& y) const {
  y.resize(x.rows(), x.cols());
  const T inv_n = T(1) / static_cast<T>(x.rows());
  for (Eigen::Index b = 0; b < x.cols(); ++b) {
    const auto column = x.col(b).array();
    const T mean = column.sum() * inv_n;
    const T var = (column - mean).square().sum() * inv_n;
    const T inv_std = T(1) / std::sqrt(var + eps_);
    y.col(b).array() =
        (column - mean) * inv_std * gain_.value.col(0).array() + bias_.value.col(0).array();
  }
}

template <typename T>
std::string LayerNorm<T>::describe() const {
  return "LayerNorm(" + std::to_string(in_dim()) + ")";
}

// ---------------------------------------------------------------------------------------------
// Activations

template <typename T>
ActivationLayer<T>::ActivationLayer(Activation kind, Eigen::Index dim) : kind_(kind), dim_(dim) {}

template <typename T>
void ActivationLayer<T>::infer(const Matrix<T>& x, Matrix<T>& y) const {
  y.resize(x.rows(), x.cols());
  apply_activation<T>(kind_, x.array(), y.array());
}

template <typename T>
const Matrix<T>& ActivationLayer<T>::forward(const Matrix<T>& x) {
  input_ = &x;
  infer(x, output_);
  return output_;
}

template <typename T>
const Matrix<T>& ActivationLayer<T>::backward(const Matrix<T>& grad_out,
                                              const BackwardOptions& options) {
  if (!options.need_input_grad)
    return grad_input_;
  grad_input_.resize(grad_out.rows(), grad_out.cols());
  const auto in = input_->array();
  const auto g = grad_out.array();
  switch (kind_) {
    case Activation::identity:
      grad_input_ = grad_out;
      break;
    case Activation::relu:
      grad_input_.array() = (in > T(0)).select(g, T(0));
      break;
    case Activation::tanh:
      grad_input_.array() = g * (T(1) - output_.array().square());
      break;
    case Activation::gelu: {
      // d/dx [0.5 x (1 + erf(x/sqrt2))] = 0.5 (1 + erf(x/sqrt2)) + x phi(x)
      const T inv_sqrt_2pi = T(0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2);
      grad_input_.array() = g * (T(0.5) * (T(1) + (in * T(std::numbers::sqrt2 / 2)).erf()) +
                                 in * inv_sqrt_2pi * (T(-0.5) * in.square()).exp());
      break;
    }
  }
  return grad_input_;
}

template <typename T>
std::string ActivationLayer<T>::describe() const {
  return std::string(to_string(kind_));
}

template class Linear<float>;
template class Linear<double>;
template class LayerNorm<float>;
template class LayerNorm<double>;
template class ActivationLayer<float>;
template class ActivationLayer<double>;

}  // namespace bcpo::nn
