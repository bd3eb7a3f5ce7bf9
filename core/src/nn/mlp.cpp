#include "bcpo/nn/mlp.hpp"

#include <cstdio>
#include <optional>
#include <utility>

#include "bcpo/error.hpp"

namespace bcpo::nn {

const char* to_string(Norm n) {
  return n == Norm::layernorm ? "layernorm" : "none";
}

Norm parse_norm(std::string_view name) {
  if (name == "none")
    return Norm::none;
  if (name == "layernorm")
    return Norm::layernorm;
  throw Error("unknown norm '" + std::string(name) + "'; valid norms: none, layernorm");
}

MlpSpec MlpSpec::from_config(const ConfigSection& section, const std::string& prefix,
                             Eigen::Index input_dim, Eigen::Index output_dim) {
  MlpSpec spec;
  spec.input_dim = input_dim;
  spec.output_dim = output_dim;
  for (auto h : section.integers(prefix + "hidden"))
    spec.hidden.push_back(h);
  spec.norm = parse_norm(section.string(prefix + "norm"));
  spec.activation = parse_activation(section.string(prefix + "activation"));
  return spec;
}

std::string MlpSpec::describe() const {
  std::string out = std::to_string(input_dim);
  for (auto h : hidden)
    out += " -> " + std::to_string(h);
  out += " -> " + std::to_string(output_dim) + " (" + to_string(activation) +
         (norm == Norm::layernorm ? ", layernorm" : "") + ")";
  return out;
}

void declare_mlp_keys(ConfigSchema& schema, const std::string& prefix,
                      const std::vector<std::int64_t>& hidden, Norm norm, Activation activation,
                      const std::string& what) {
  schema.integers(prefix + "hidden", hidden, "hidden layer widths of the " + what)
      .at_least(1)
      .at_most(65536)
      .items(0, 16);
  schema.string(prefix + "norm", to_string(norm), "normalisation after each hidden layer")
      .one_of({"none", "layernorm"});
  schema.string(prefix + "activation", to_string(activation), "hidden activation")
      .one_of({"relu", "tanh", "gelu"});
}

template <typename T>
Mlp<T>::Mlp(const MlpSpec& spec, Rng& rng, const std::string& name) : spec_(spec) {
  if (spec.input_dim < 1 || spec.output_dim < 1) {
    throw Error(name + ": an MLP needs positive input and output sizes (" + spec.describe() + ")");
  }
  // Counted before anything is allocated: a typo in a width (or a huge window) is a clear
  // error, not an out-of-memory kill.
  double parameters = 0;
  Eigen::Index in = spec.input_dim;
  for (const Eigen::Index h : spec.hidden) {
    parameters += (static_cast<double>(in) + 1) * static_cast<double>(h);
    in = h;
  }
  parameters += (static_cast<double>(in) + 1) * static_cast<double>(spec.output_dim);
  if (parameters > kMaxMlpParameters) {
    char text[160];
    std::snprintf(text, sizeof text,
                  ": %.3g parameters (%.1f GiB with gradients and Adam moments) is over the "
                  "limit of %.0fM; lower the hidden sizes",
                  parameters, parameters * sizeof(T) * 4 / (1024.0 * 1024 * 1024),
                  kMaxMlpParameters / 1e6);
    throw Error(name + ": " + spec.describe() + text);
  }
  Eigen::Index width = spec.input_dim;
  for (std::size_t i = 0; i < spec.hidden.size(); ++i) {
    const std::string layer = name + ".hidden" + std::to_string(i);
    if (spec.norm == Norm::layernorm) {
      layers_.push_back(std::make_unique<Linear<T>>(width, spec.hidden[i], rng, layer));
      layers_.push_back(std::make_unique<LayerNorm<T>>(spec.hidden[i], layer + ".norm"));
      layers_.push_back(std::make_unique<ActivationLayer<T>>(spec.activation, spec.hidden[i]));
    } else {
      // Without a norm in between, the activation is fused into the linear layer.
      layers_.push_back(
          std::make_unique<Linear<T>>(width, spec.hidden[i], rng, layer, spec.activation));
    }
    width = spec.hidden[i];
  }
  layers_.push_back(std::make_unique<Linear<T>>(width, spec.output_dim, rng, name + ".head",
                                                spec.output_activation));
}

template <typename T>
const Matrix<T>& Mlp<T>::forward(const Matrix<T>& x) {
  if (x.rows() != spec_.input_dim) {
    throw Error("MLP " + spec_.describe() + ": input has " + std::to_string(x.rows()) +
                " rows, expected " + std::to_string(spec_.input_dim));
  }
  const Matrix<T>* h = &x;
  for (auto& layer : layers_)
    h = &layer->forward(*h);
  return *h;
}

template <typename T>
void Mlp<T>::infer(const Matrix<T>& x, Matrix<T>& y) {
  if (x.rows() != spec_.input_dim) {
    throw Error("MLP " + spec_.describe() + ": input has " + std::to_string(x.rows()) +
                " rows, expected " + std::to_string(spec_.input_dim));
  }
  const Matrix<T>* h = &x;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    Matrix<T>& out = i + 1 == layers_.size() ? y : scratch_[i % 2];
    layers_[i]->infer(*h, out);
    h = &out;
  }
}

template <typename T>
const Matrix<T>& Mlp<T>::backward(const Matrix<T>& grad_out, const BackwardOptions& options) {
  const Matrix<T>* g = &grad_out;
  BackwardOptions inner = options;
  inner.need_input_grad = true;
  bool through_activation = false;  // *g is already dL/d(W x + b) of layer i (the one above did it)
  for (std::size_t i = layers_.size(); i-- > 0;) {
    // Only the first layer may skip its input gradient.
    const BackwardOptions& layer_options = i == 0 ? options : inner;
    auto* linear = dynamic_cast<Linear<T>*>(layers_[i].get());
    if (linear == nullptr) {
      g = &layers_[i]->backward(*g, layer_options);
      through_activation = false;
      continue;
    }
    // A dense layer below with a fused ReLU: its derivative goes into this layer's dL/dx as the
    // kernel stores it (the layer's input is that ReLU's output), not in a pass of its own.
    const auto* below = i > 0 ? dynamic_cast<const Linear<T>*>(layers_[i - 1].get()) : nullptr;
    const bool relu_below = below != nullptr && below->fused_ == Activation::relu;
    g = &linear->backward_chained(*g, layer_options, through_activation, relu_below);
    through_activation = relu_below;
  }
  return *g;
}

template <typename T>
ConstMatrixView<T> Mlp<T>::backward_columns(const ConstMatrixView<T>& grad_out,
                                            std::span<const Eigen::Index> columns) {
  if (grad_out.rows() != spec_.output_dim ||
      grad_out.cols() != static_cast<Eigen::Index>(columns.size())) {
    throw Error("MLP " + spec_.describe() + ": backward_columns got a " +
                std::to_string(grad_out.rows()) + "x" + std::to_string(grad_out.cols()) +
                " gradient for " + std::to_string(columns.size()) + " columns");
  }
  // A Ref cannot be re-seated: each layer's result is held in a fresh one.
  std::optional<ConstMatrixView<T>> g(grad_out);
  bool through_activation = false;  // as in backward()
  for (std::size_t i = layers_.size(); i-- > 0;) {
    auto* linear = dynamic_cast<Linear<T>*>(layers_[i].get());
    const auto* below = i > 0 ? dynamic_cast<const Linear<T>*>(layers_[i - 1].get()) : nullptr;
    const bool relu_below =
        linear != nullptr && below != nullptr && below->fused_ == Activation::relu;
    ConstMatrixView<T> next = linear != nullptr ? linear->backward_columns_chained(
                                                      *g, columns, through_activation, relu_below)
                                                : layers_[i]->backward_columns(*g, columns);
    g.emplace(next);
    through_activation = relu_below;
  }
  return *g;
}

template <typename T>
ParameterList<T> Mlp<T>::parameters() {
  ParameterList<T> out;
  for (auto& layer : layers_) {
    for (auto* p : layer->parameters())
      out.push_back(p);
  }
  return out;
}

template <typename T>
ConstParameterList<T> Mlp<T>::parameters() const {
  ConstParameterList<T> out;
  for (const auto& layer : layers_) {
    for (const auto* p : std::as_const(*layer).parameters())
      out.push_back(p);
  }
  return out;
}

template <typename T>
Eigen::Index Mlp<T>::num_parameters() const {
  Eigen::Index n = 0;
  for (auto* p : parameters())
    n += p->size();
  return n;
}

template <typename T>
double Mlp<T>::forward_flops_per_sample() const {
  double flops = 0;
  Eigen::Index width = spec_.input_dim;
  for (auto h : spec_.hidden) {
    flops += 2.0 * static_cast<double>(width * h);
    width = h;
  }
  return flops + 2.0 * static_cast<double>(width * spec_.output_dim);
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace bcpo::nn
