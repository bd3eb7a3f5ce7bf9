#pragma once
// Multi-layer perceptrons built from a spec such as the paper's encoder trunk
// (hidden [512, 512, 128], LayerNorm, GeLU) or the actor and critics (hidden [256, 256], ReLU).
// Each hidden layer is Linear -> [LayerNorm] -> activation; then a Linear head of output_dim,
// optionally followed by an output activation.
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/nn/layers.hpp"

namespace bcpo::nn {

enum class Norm { none, layernorm };
const char* to_string(Norm n);
Norm parse_norm(std::string_view name);

struct MlpSpec {
  Eigen::Index input_dim = 0;
  std::vector<Eigen::Index> hidden;
  Eigen::Index output_dim = 0;
  Norm norm = Norm::none;
  Activation activation = Activation::relu;
  Activation output_activation = Activation::identity;

  // Reads `hidden`, `norm` and `activation` from a config section (keys declared by
  // declare_mlp_keys with the given defaults).
  static MlpSpec from_config(const ConfigSection& section, const std::string& prefix,
                             Eigen::Index input_dim, Eigen::Index output_dim);
  std::string describe() const;
};

// Declares `<prefix>hidden`, `<prefix>norm`, `<prefix>activation` in a plugin's schema.
void declare_mlp_keys(ConfigSchema& schema, const std::string& prefix,
                      const std::vector<std::int64_t>& hidden, Norm norm, Activation activation,
                      const std::string& what);

// The most parameters one network may have (64M: 1 GiB in float32 with its gradients and Adam
// moments); more is refused by the constructor before any allocation.
inline constexpr double kMaxMlpParameters = 64e6;

template <typename T>
class BCPO_API Mlp {
 public:
  Mlp(const MlpSpec& spec, Rng& rng, const std::string& name = "mlp");

  const Matrix<T>& forward(const Matrix<T>& x);
  const Matrix<T>& backward(const Matrix<T>& grad_out, const BackwardOptions& options = {});
  // dL/dx at some of the last forward's columns, no parameter gradients (Layer::backward_columns).
  ConstMatrixView<T> backward_columns(const ConstMatrixView<T>& grad_out,
                                      std::span<const Eigen::Index> columns);
  // Forward without caches for backward (see Layer::infer); writes y.
  void infer(const Matrix<T>& x, Matrix<T>& y);

  // The pool of every layer (Layer::set_pool); nullptr for one thread. Results do not depend on
  // it. A network used from inside a pool task runs its own products on that thread.
  void set_pool(WorkerPool* pool) {
    for (auto& layer : layers_)
      layer->set_pool(pool);
  }

  const MlpSpec& spec() const { return spec_; }
  ParameterList<T> parameters();
  ConstParameterList<T> parameters() const;
  Eigen::Index num_parameters() const;
  // Multiply-adds of the dense layers, x2: the FLOPs of one forward pass of one sample.
  double forward_flops_per_sample() const;
  std::vector<std::unique_ptr<Layer<T>>>& layers() { return layers_; }

 private:
  MlpSpec spec_;
  std::vector<std::unique_ptr<Layer<T>>> layers_;
  Matrix<T> scratch_[2];  // ping-pong buffers of infer()
};

}  // namespace bcpo::nn
