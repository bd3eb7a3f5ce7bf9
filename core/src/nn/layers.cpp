#include "bcpo/nn/layers.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <type_traits>

#include <unsupported/Eigen/SpecialFunctions>

#include "bcpo/error.hpp"
#include "bcpo/nn/gemm.hpp"
#include "bcpo/parallel.hpp"
#include "gemm_internal.hpp"

#include "simd.hpp"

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
// The three products of a dense layer into outputs of the right shape; float goes to the
// layers' own kernel (gemm.hpp).
template <typename T, typename Out>
void multiply(const ConstMatrixView<T>& w, const ConstMatrixView<T>& x, Out&& y) {
  if constexpr (std::is_same_v<T, float>)
    fast_gemm::multiply(w, x, y);
  else
    y.noalias() = w * x;
}

template <typename T, typename Out>
void add_multiply_transposed_rhs(const ConstMatrixView<T>& g, const ConstMatrixView<T>& x,
                                 Out&& sum) {
  if constexpr (std::is_same_v<T, float>)
    fast_gemm::add_multiply_transposed_rhs(g, x, sum);
  else
    sum.noalias() += g * x.transpose();
}

template <typename T, typename Out>
void multiply_transposed_lhs(const ConstMatrixView<T>& w, const ConstMatrixView<T>& g, Out&& y) {
  if constexpr (std::is_same_v<T, float>)
    fast_gemm::multiply_transposed_lhs(w, g, y);
  else
    y.noalias() = w.transpose() * g;
}

// y = w^T g where `positive` > 0, +0 elsewhere: dL/dx through the ReLU of the layer below (whose
// output `positive` is), as its own select would give it; y's columns are the batch's, or the
// columns named.
template <typename T, typename Out>
void multiply_transposed_lhs_where_positive(const ConstMatrixView<T>& w,
                                            const ConstMatrixView<T>& g,
                                            const ConstMatrixView<T>& positive, Out&& y,
                                            std::span<const Eigen::Index> columns = {}) {
  if constexpr (std::is_same_v<T, float>) {
    fast_gemm::multiply_transposed_lhs_where_positive(w, g, positive, y, columns);
  } else {
    y.noalias() = w.transpose() * g;
    for (Eigen::Index c = 0; c < y.cols(); ++c) {
      const Eigen::Index b = columns.empty() ? c : columns[static_cast<std::size_t>(c)];
      y.col(c) = (positive.col(b).array() > T(0)).select(y.col(c).array(), T(0)).matrix();
    }
  }
}

// y = act(w x + b) where the kernel applies the bias and activation as it stores (float; the
// identity or ReLU): true when done, false when the caller must (double, tanh, GeLU).
template <typename T, typename Out>
bool multiply_add_bias_fused(Activation kind, const ConstMatrixView<T>& w,
                             const ConstMatrixView<T>& x, const Matrix<T>& bias, Out&& y) {
  if constexpr (std::is_same_v<T, float>) {
    if (kind == Activation::identity || kind == Activation::relu) {
      fast_gemm::multiply_add_bias(w, x, bias, kind == Activation::relu, y);
      return true;
    }
  }
  return false;
}

// A product is split in two only when each half keeps at least this many rows or columns and the
// kernel takes both halves: its blocks of columns, or of 8 or more rows, keep every bit
// (fast_gemm::uses_kernel), so the split changes no result.
constexpr Eigen::Index kSplitMin = 16;
// A backward pass is split only from this many multiply-adds (out x in x batch) on: a critic's
// or an actor's first layer (17-23 inputs, 256 outputs, batch 128: 0.6-0.8 M) ran 2-3x slower
// split than whole on the AMD VM, its 256 x 256 layers (8.4 M) gain.
constexpr Eigen::Index kSplitMinMacs = Eigen::Index{1} << 21;
// Where to split n rows or columns: a multiple of 16 near the middle, so that both halves start
// where the whole would have a vector boundary.
inline Eigen::Index split_point(Eigen::Index n) {
  return std::max<Eigen::Index>(kSplitMin, (n / 2) / 16 * 16);
}
// Whether a product whose `split` dimension is cut in two (the other two: `other`, `depth`)
// keeps every bit: the kernel must take the whole and both halves.
template <typename T>
bool splittable(Eigen::Index split, Eigen::Index other, Eigen::Index depth) {
  return std::is_same_v<T, float> && split >= 2 * kSplitMin &&
         fast_gemm::uses_kernel(kSplitMin, other, depth) &&
         fast_gemm::uses_kernel(split, other, depth);
}

// The leading `cols` columns of a buffer that only grows (backward_columns' batches vary).
template <typename T>
auto leading_columns(Matrix<T>& buffer, Eigen::Index rows, Eigen::Index cols) {
  if (buffer.rows() != rows || buffer.cols() < cols)
    buffer.resize(rows, std::max(cols, buffer.cols()));
  return buffer.leftCols(cols);
}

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

// y = act(y + bias) for the activations the kernel does not apply as it stores. A float tanh
// runs over the whole block (a one-row head's columns are single floats, which Eigen's tanh took
// one at a time; its vector and scalar forms give the same bits); the others column by column,
// as Eigen's vector paths for GeLU's erf differ from its scalar one in a column's last floats.
template <typename T, typename Out>
void apply_activation_with_bias(Activation kind, const Matrix<T>& bias, Out& y) {
  if (std::is_same_v<T, float> && kind == Activation::tanh) {
    y.colwise() += bias.col(0);
    y = y.array().tanh().matrix();
    return;
  }
  for (Eigen::Index b = 0; b < y.cols(); ++b) {
    auto column = y.col(b).array();
    apply_activation<T>(kind, column + bias.col(0).array(), column);
  }
}

// dst[i] = y[i] > 0 ? grad[i] : +0 over n floats: Eigen 3.4's select() has no vector path, and
// GCC vectorized its scalar loop at 256 bits (most of Linear::backward's own time in a small
// run). The same comparison (false for NaN) and the same +0, so the same bits.
void relu_backward(const float* y, const float* grad, float* dst, Eigen::Index n) {
#if defined(__AVX512F__)
  const __m512 zero = _mm512_setzero_ps();
  for (Eigen::Index i = 0; i < n; i += 16) {
    const __mmask16 lanes = simd::first_lanes(n - i);
    const __mmask16 on =
        _mm512_mask_cmp_ps_mask(lanes, _mm512_maskz_loadu_ps(lanes, y + i), zero, _CMP_GT_OQ);
    _mm512_mask_storeu_ps(dst + i, lanes, _mm512_maskz_loadu_ps(on, grad + i));
  }
#else
  for (Eigen::Index i = 0; i < n; ++i)
    dst[i] = y[i] > 0.0f ? grad[i] : 0.0f;
#endif
}

// Whether three same-shaped array expressions are each one contiguous run of floats.
template <typename A, typename B, typename C>
bool contiguous_alike(const A& a, const B& b, const C& c) {
  const auto dense = [](const auto& e) {
    return e.innerStride() == 1 && (e.cols() == 1 || e.outerStride() == e.rows());
  };
  return a.rows() == c.rows() && a.cols() == c.cols() && b.rows() == c.rows() &&
         b.cols() == c.cols() && dense(a) && dense(b) && dense(c);
}

// dst = grad * act'(.), from the activation's output y (relu, tanh) or its input x (gelu).
template <typename T, typename Y, typename X, typename G, typename Dst>
void activation_backward(Activation kind, const Y& y, const X& x, const G& grad, Dst&& dst) {
  switch (kind) {
    case Activation::identity:
      dst = grad;
      break;
    case Activation::relu:
      if constexpr (std::is_same_v<T, float>) {
        if (contiguous_alike(y, grad, dst)) {
          relu_backward(y.data(), grad.data(), dst.data(), dst.size());
          break;
        }
      }
      dst = (y > T(0)).select(grad, T(0));
      break;
    case Activation::tanh:
      dst = grad * (T(1) - y.square());
      break;
    case Activation::gelu:
      // d/dx [0.5 x (1 + erf(x/sqrt2))] = 0.5 (1 + erf(x/sqrt2)) + x phi(x)
      dst = grad * (T(0.5) * (T(1) + (x * T(kSqrtHalf)).erf()) +
                    x * T(kInvSqrt2Pi) * (T(-0.5) * x.square()).exp());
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
void Linear<T>::forward_columns(const Matrix<T>& x, Eigen::Index begin, Eigen::Index end) {
  const Eigen::Index n = end - begin;
  auto out = output_.middleCols(begin, n);
  if (multiply_add_bias_fused<T>(fused_, weight_.value, x.middleCols(begin, n), bias_.value, out))
    return;
  multiply<T>(weight_.value, x.middleCols(begin, n), out);
  if (fused_ == Activation::gelu) {
    auto pre = pre_activation_.middleCols(begin, n);
    pre = out.colwise() + bias_.value.col(0);
    apply_activation<T>(fused_, pre.array(), out.array());
  } else if (fused_ == Activation::identity) {
    out.colwise() += bias_.value.col(0);
  } else {
    apply_activation_with_bias<T>(fused_, bias_.value, out);
  }
}

template <typename T>
const Matrix<T>& Linear<T>::forward(const Matrix<T>& x) {
  input_ = &x;
  const Eigen::Index batch = x.cols();
  output_.resize(out_dim(), batch);
  if (fused_ == Activation::gelu)
    pre_activation_.resize(out_dim(), batch);
  // Each column of the output is its own product: two blocks of columns change no bit.
  if (pool_ != nullptr && pool_->threads() > 1 && splittable<T>(batch, out_dim(), in_dim())) {
    const Eigen::Index half = split_point(batch);
    pool_->run([&] { forward_columns(x, 0, half); }, [&] { forward_columns(x, half, batch); });
  } else {
    forward_columns(x, 0, batch);
  }
  return output_;
}

template <typename T>
const Matrix<T>& Linear<T>::backward(const Matrix<T>& grad_out, const BackwardOptions& options) {
  return backward_chained(grad_out, options, false, false);
}

template <typename T>
const Matrix<T>& Linear<T>::backward_chained(const Matrix<T>& grad_out,
                                             const BackwardOptions& options,
                                             bool grad_out_through_activation,
                                             bool input_through_relu) {
  const Eigen::Index out = out_dim(), in = in_dim(), batch = grad_out.cols();
  // dL/d(W x + b) into `dst` (grad_out itself when no activation is fused, or the layer above
  // applied it).
  const auto through_activation = [&](Matrix<T>& dst) -> const Matrix<T>& {
    if (fused_ == Activation::identity || grad_out_through_activation)
      return grad_out;
    dst.resize(grad_out.rows(), grad_out.cols());
    activation_backward<T>(fused_, output_.array(), pre_activation_.array(), grad_out.array(),
                           dst.array());
    return dst;
  };
  // Rows [begin, end) of dW += g x^T: each element is the same dot product over the batch
  // however the rows are split.
  const auto weight_rows = [&](const Matrix<T>& g, Eigen::Index begin, Eigen::Index end) {
    add_multiply_transposed_rhs<T>(g.middleRows(begin, end - begin), *input_,
                                   weight_.grad.middleRows(begin, end - begin));
  };
  const auto bias_grad = [&](const Matrix<T>& g) {
    bias_.grad.col(0).noalias() += g.rowwise().sum();
  };
  // Columns [begin, end) of dx = W^T g (through the ReLU below when chained): each column is its
  // own product.
  const auto input_columns = [&](const Matrix<T>& g, Eigen::Index begin, Eigen::Index end) {
    const Eigen::Index n = end - begin;
    if (input_through_relu) {
      multiply_transposed_lhs_where_positive<T>(weight_.value, g.middleCols(begin, n),
                                                input_->middleCols(begin, n),
                                                grad_input_.middleCols(begin, n));
    } else {
      multiply_transposed_lhs<T>(weight_.value, g.middleCols(begin, n),
                                 grad_input_.middleCols(begin, n));
    }
  };
  if (options.need_input_grad)
    grad_input_.resize(in, batch);
  WorkerPool* const pool = pool_;
  // A split pays only where each half's product outweighs what the pieces cost in moving data
  // between the cores: on the 2-vCPU AMD VM a cache line written by one core after the other
  // read it costs ~10 ns (docs/performance.md), so the second thread computes the activation's
  // derivative itself into a buffer of its own (the same floats: no bit changes) instead of
  // reading the caller's, and small products are not split at all.
  const bool pooled = pool != nullptr && pool->threads() > 1 && out * in * batch >= kSplitMinMacs;
  if (pooled && options.accumulate_param_grads && options.need_input_grad) {
    // The input gradient is the smaller result (in x batch against out x in): it is the one
    // that crosses to the other thread; the weight gradient stays where the optimizer reads it.
    pool->run(
        [&] {
          const Matrix<T>& g = through_activation(grad_output_);
          weight_rows(g, 0, out);
          bias_grad(g);
        },
        [&] { input_columns(through_activation(second_grad_output_), 0, batch); });
  } else if (pooled && options.accumulate_param_grads && splittable<T>(out, in, batch)) {
    const Eigen::Index half = split_point(out);
    pool->run(
        [&] {
          const Matrix<T>& g = through_activation(grad_output_);
          weight_rows(g, 0, half);
          bias_grad(g);
        },
        [&] { weight_rows(through_activation(second_grad_output_), half, out); });
  } else if (pooled && options.need_input_grad && splittable<T>(batch, in, out)) {
    const Eigen::Index half = split_point(batch);
    pool->run([&] { input_columns(through_activation(grad_output_), 0, half); },
              [&] { input_columns(through_activation(second_grad_output_), half, batch); });
  } else {
    const Matrix<T>& g = through_activation(grad_output_);
    if (options.accumulate_param_grads) {
      weight_rows(g, 0, out);
      bias_grad(g);
    }
    if (options.need_input_grad)
      input_columns(g, 0, batch);
  }
  return grad_input_;
}

template <typename T>
ConstMatrixView<T> Linear<T>::backward_columns(const ConstMatrixView<T>& grad_out,
                                               std::span<const Eigen::Index> columns) {
  return backward_columns_chained(grad_out, columns, false, false);
}

template <typename T>
ConstMatrixView<T> Linear<T>::backward_columns_chained(const ConstMatrixView<T>& grad_out,
                                                       std::span<const Eigen::Index> columns,
                                                       bool grad_out_through_activation,
                                                       bool input_through_relu) {
  const auto count = static_cast<Eigen::Index>(columns.size());
  auto grad_input = leading_columns(column_grad_input_, in_dim(), count);
  const auto input_gradient = [&](const ConstMatrixView<T>& g) {
    if (input_through_relu) {
      multiply_transposed_lhs_where_positive<T>(weight_.value, g, *input_, grad_input, columns);
    } else {
      multiply_transposed_lhs<T>(weight_.value, g, grad_input);
    }
  };
  if (fused_ == Activation::identity || grad_out_through_activation) {
    input_gradient(grad_out);
    return grad_input;
  }
  auto grad_output = leading_columns(column_grad_output_, out_dim(), count);
  for (Eigen::Index c = 0; c < count; ++c) {
    const Eigen::Index b = columns[static_cast<std::size_t>(c)];
    // pre_activation_ exists for GeLU only; the others never read that argument.
    const auto pre = fused_ == Activation::gelu ? pre_activation_.col(b) : output_.col(b);
    activation_backward<T>(fused_, output_.col(b).array(), pre.array(), grad_out.col(c).array(),
                           grad_output.col(c).array());
  }
  input_gradient(grad_output);
  return grad_input;
}

template <typename T>
void Linear<T>::infer(const Matrix<T>& x, Matrix<T>& y) const {
  const Eigen::Index batch = x.cols();
  y.resize(out_dim(), batch);
  const auto columns = [&](Eigen::Index begin, Eigen::Index end) {
    if (multiply_add_bias_fused<T>(fused_, weight_.value, x.middleCols(begin, end - begin),
                                   bias_.value, y.middleCols(begin, end - begin)))
      return;
    multiply<T>(weight_.value, x.middleCols(begin, end - begin), y.middleCols(begin, end - begin));
    auto block = y.middleCols(begin, end - begin);
    apply_activation_with_bias<T>(fused_, bias_.value, block);
  };
  if (pool_ != nullptr && pool_->threads() > 1 && splittable<T>(batch, out_dim(), in_dim())) {
    const Eigen::Index half = split_point(batch);
    pool_->run([&] { columns(0, half); }, [&] { columns(half, batch); });
  } else {
    columns(0, batch);
  }
}

template <typename T>
std::string Linear<T>::describe() const {
  return "Linear(" + std::to_string(in_dim()) + " -> " + std::to_string(out_dim()) +
         (fused_ == Activation::identity ? "" : std::string(", ") + to_string(fused_)) + ")";
}

// ---------------------------------------------------------------------------------------------
// LayerNorm

namespace {
// dL/dx of one sample from dL/dy, its normalised input xhat and 1/std; g is scratch.
// dx = inv_std / n * (n g - sum(g) - xhat sum(g xhat)), g = dL/dy * gain.
template <typename T, typename Grad, typename Xhat, typename Gain, typename Scratch, typename Dst>
void layernorm_input_gradient(const Grad& grad_out, const Xhat& xhat, const Gain& gain, T inv_std,
                              Scratch&& g, Dst&& dst) {
  const T inv_n = T(1) / static_cast<T>(xhat.size());
  g = grad_out * gain;
  const T sum_g = g.sum();
  const T sum_g_xhat = (g * xhat).sum();
  dst = inv_std * (g - inv_n * sum_g - xhat * (inv_n * sum_g_xhat));
}
}  // namespace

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
    for (Eigen::Index b = 0; b < batch; ++b) {
      layernorm_input_gradient(grad_out.col(b).array(), normalized_.col(b).array(),
                               gain_.value.col(0).array(), inv_std_[b],
                               grad_normalized_.col(b).array(), grad_input_.col(b).array());
    }
  }
  return grad_input_;
}

template <typename T>
ConstMatrixView<T> LayerNorm<T>::backward_columns(const ConstMatrixView<T>& grad_out,
                                                  std::span<const Eigen::Index> columns) {
  const Eigen::Index n = grad_out.rows();
  const auto count = static_cast<Eigen::Index>(columns.size());
  auto grad_input = leading_columns(column_grad_input_, n, count);
  auto grad_normalized = leading_columns(column_grad_normalized_, n, count);
  for (Eigen::Index c = 0; c < count; ++c) {
    const Eigen::Index b = columns[static_cast<std::size_t>(c)];
    layernorm_input_gradient(grad_out.col(c).array(), normalized_.col(b).array(),
                             gain_.value.col(0).array(), inv_std_[b],
                             grad_normalized.col(c).array(), grad_input.col(c).array());
  }
  return grad_input;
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
  activation_backward<T>(kind_, output_.array(), input_->array(), grad_out.array(),
                         grad_input_.array());
  return grad_input_;
}

template <typename T>
ConstMatrixView<T> ActivationLayer<T>::backward_columns(const ConstMatrixView<T>& grad_out,
                                                        std::span<const Eigen::Index> columns) {
  const auto count = static_cast<Eigen::Index>(columns.size());
  auto grad_input = leading_columns(column_grad_input_, dim_, count);
  for (Eigen::Index c = 0; c < count; ++c) {
    const Eigen::Index b = columns[static_cast<std::size_t>(c)];
    activation_backward<T>(kind_, output_.col(b).array(), input_->col(b).array(),
                           grad_out.col(c).array(), grad_input.col(c).array());
  }
  return grad_input;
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
