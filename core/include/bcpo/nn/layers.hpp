#pragma once
// Layers with hand-written backward passes. Batched: x is in_dim x B (one column per sample).
//
// forward(x) returns the layer's output buffer (valid until the next forward) and caches what
// backward needs; it may keep a pointer to x, so the caller keeps x alive and unchanged until
// backward. backward(grad_out) accumulates the parameter gradients (unless told not to) and
// returns dL/dx (unless told not to). Buffers are resized only when the batch size changes, so
// after the first call with a given batch size no layer allocates.
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "bcpo/export.hpp"
#include "bcpo/nn/tensor.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {
class WorkerPool;
}

namespace bcpo::nn {

enum class Activation { identity, relu, tanh, gelu };

// "identity", "relu", "tanh", "gelu"; parse throws bcpo::Error naming the valid ones.
const char* to_string(Activation a);
Activation parse_activation(std::string_view name);

struct BackwardOptions {
  bool need_input_grad = true;         // false for a network's first layer in a plain update
  bool accumulate_param_grads = true;  // false to get input gradients only (SAC's actor loss
                                       // through the critics)
};

template <typename T>
class Mlp;

template <typename T>
class BCPO_API Layer {
 public:
  virtual ~Layer() = default;
  virtual Eigen::Index in_dim() const = 0;
  virtual Eigen::Index out_dim() const = 0;
  virtual const Matrix<T>& forward(const Matrix<T>& x) = 0;
  virtual const Matrix<T>& backward(const Matrix<T>& grad_out, const BackwardOptions& options) = 0;
  // y = layer(x) without caching anything for backward (acting, targets, encoding): it leaves
  // the training buffers alone, so a batch of 1 between training batches reallocates nothing.
  virtual void infer(const Matrix<T>& x, Matrix<T>& y) const = 0;
  // dL/dx at some of the last forward's columns only, no parameter gradients (SAC's actor loss
  // goes through each critic only where it is the smaller one): grad_out has a column per
  // entry of `columns` (indices into the forward's batch), and so has the result, which is
  // valid until the next call. Its buffers only grow, so steady use allocates nothing.
  virtual ConstMatrixView<T> backward_columns(const ConstMatrixView<T>& grad_out,
                                              std::span<const Eigen::Index> columns) = 0;
  virtual ParameterList<T> parameters() { return {}; }
  virtual ConstParameterList<T> parameters() const { return {}; }
  virtual std::string describe() const = 0;
  // A pool of two threads for the layer's products (nullptr: one thread). A dense layer splits
  // its products in two (blocks of rows or columns, or the weight and input gradients side by
  // side) only where every bit of the result stays the same (gemm.hpp, uses_kernel).
  virtual void set_pool(WorkerPool* /*pool*/) {}
};

// y = act(W x + b), act = identity unless an activation is fused in (saves a pass over memory
// each way: the bias, the activation and their derivatives are applied in one sweep).
// Initialised like PyTorch's nn.Linear: W and b uniform in +-1/sqrt(fan_in) (Kaiming-uniform
// with a = sqrt(5)).
template <typename T>
class BCPO_API Linear final : public Layer<T> {
 public:
  Linear(Eigen::Index in_dim, Eigen::Index out_dim, Rng& rng, const std::string& name = "linear",
         Activation fused = Activation::identity);
  Eigen::Index in_dim() const override { return weight_.value.cols(); }
  Eigen::Index out_dim() const override { return weight_.value.rows(); }
  const Matrix<T>& forward(const Matrix<T>& x) override;
  const Matrix<T>& backward(const Matrix<T>& grad_out, const BackwardOptions& options) override;
  void infer(const Matrix<T>& x, Matrix<T>& y) const override;
  ConstMatrixView<T> backward_columns(const ConstMatrixView<T>& grad_out,
                                      std::span<const Eigen::Index> columns) override;
  ParameterList<T> parameters() override { return {&weight_, &bias_}; }
  ConstParameterList<T> parameters() const override { return {&weight_, &bias_}; }
  std::string describe() const override;
  void set_pool(WorkerPool* pool) override { pool_ = pool; }

  Parameter<T>& weight() { return weight_; }
  Parameter<T>& bias() { return bias_; }

 private:
  // An Mlp chains its dense layers' backward passes (and backward_columns): a layer whose input is
  // the output of a Linear with a fused ReLU applies that ReLU's derivative to dL/dx as its kernel
  // stores it
  // (`input_through_relu`), and the layer below then takes grad_out as already through its
  // activation (`grad_out_through_activation`), so no pass of its own goes over a hidden
  // layer's gradient. The same bits as backward().
  friend class Mlp<T>;
  const Matrix<T>& backward_chained(const Matrix<T>& grad_out, const BackwardOptions& options,
                                    bool grad_out_through_activation, bool input_through_relu);
  ConstMatrixView<T> backward_columns_chained(const ConstMatrixView<T>& grad_out,
                                              std::span<const Eigen::Index> columns,
                                              bool grad_out_through_activation,
                                              bool input_through_relu);

  Parameter<T> weight_;  // out x in
  Parameter<T> bias_;    // out x 1
  // Columns [begin, end) of the output: act(W x + b), and W x + b too for GeLU.
  void forward_columns(const Matrix<T>& x, Eigen::Index begin, Eigen::Index end);

  Activation fused_;
  WorkerPool* pool_ = nullptr;
  const Matrix<T>* input_ = nullptr;
  Matrix<T> pre_activation_;  // kept only for GeLU, whose derivative needs it
  Matrix<T> output_;
  Matrix<T> grad_output_;         // dL/d(W x + b) when an activation is fused
  Matrix<T> second_grad_output_;  // the same, computed by a split backward pass's second piece
  Matrix<T> grad_input_;
  Matrix<T> column_grad_output_;  // backward_columns' buffers (leading columns used)
  Matrix<T> column_grad_input_;
};

// Per-sample normalisation over the features, then a learnable gain and bias (eps 1e-5, the
// biased variance, as PyTorch's nn.LayerNorm).
template <typename T>
class BCPO_API LayerNorm final : public Layer<T> {
 public:
  explicit LayerNorm(Eigen::Index dim, const std::string& name = "layernorm", T eps = T(1e-5));
  Eigen::Index in_dim() const override { return gain_.value.rows(); }
  Eigen::Index out_dim() const override { return gain_.value.rows(); }
  const Matrix<T>& forward(const Matrix<T>& x) override;
  const Matrix<T>& backward(const Matrix<T>& grad_out, const BackwardOptions& options) override;
  void infer(const Matrix<T>& x, Matrix<T>& y) const override;
  ConstMatrixView<T> backward_columns(const ConstMatrixView<T>& grad_out,
                                      std::span<const Eigen::Index> columns) override;
  ParameterList<T> parameters() override { return {&gain_, &bias_}; }
  ConstParameterList<T> parameters() const override { return {&gain_, &bias_}; }
  std::string describe() const override;

 private:
  T eps_;
  Parameter<T> gain_;  // dim x 1, initialised to 1
  Parameter<T> bias_;  // dim x 1, initialised to 0
  Matrix<T> normalized_;
  RowVector<T> inv_std_;
  Matrix<T> output_;
  Matrix<T> grad_input_;
  Matrix<T> grad_normalized_;
  Matrix<T> column_grad_input_;
  Matrix<T> column_grad_normalized_;
};

// Elementwise activation. GeLU is the exact form 0.5 x (1 + erf(x / sqrt 2)), PyTorch's default.
template <typename T>
class BCPO_API ActivationLayer final : public Layer<T> {
 public:
  ActivationLayer(Activation kind, Eigen::Index dim);
  Eigen::Index in_dim() const override { return dim_; }
  Eigen::Index out_dim() const override { return dim_; }
  const Matrix<T>& forward(const Matrix<T>& x) override;
  const Matrix<T>& backward(const Matrix<T>& grad_out, const BackwardOptions& options) override;
  void infer(const Matrix<T>& x, Matrix<T>& y) const override;
  ConstMatrixView<T> backward_columns(const ConstMatrixView<T>& grad_out,
                                      std::span<const Eigen::Index> columns) override;
  std::string describe() const override;
  Activation kind() const { return kind_; }

 private:
  Activation kind_;
  Eigen::Index dim_;
  const Matrix<T>* input_ = nullptr;
  Matrix<T> output_;
  Matrix<T> grad_input_;
  Matrix<T> column_grad_input_;
};

}  // namespace bcpo::nn
