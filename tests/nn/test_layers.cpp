// Layers and MLPs: float64 finite-difference checks of every backward pass, and their values.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <vector>

#include "bcpo/nn/gemm.hpp"
#include "bcpo/nn/layers.hpp"
#include "bcpo/nn/mlp.hpp"
#include "gradcheck.hpp"

using bcpo::nn::Activation;
using bcpo::test::MatrixD;
using bcpo::test::numeric_gradient;
using bcpo::test::relative_error;

namespace {

MatrixD random_matrix(Eigen::Index rows, Eigen::Index cols, bcpo::Rng& rng, double scale = 1.0) {
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = scale * rng.normal();
  return m;
}

// Checks a layer: the scalar is sum(C .* layer(x)) for a random C, so dL/dy = C.
void check_layer(bcpo::nn::Layer<double>& layer, MatrixD x, bcpo::Rng& rng) {
  const MatrixD c = random_matrix(layer.out_dim(), x.cols(), rng);
  const auto loss = [&] { return (layer.forward(x).array() * c.array()).sum(); };
  for (auto* p : layer.parameters())
    p->grad.setZero();
  layer.forward(x);
  const MatrixD grad_x = layer.backward(c, {});
  CHECK(relative_error(grad_x, numeric_gradient(x, loss)) < 1e-6);
  for (auto* p : layer.parameters()) {
    INFO(p->name);
    CHECK(relative_error(p->grad, numeric_gradient(p->value, loss)) < 1e-6);
  }
}

}  // namespace

TEST_CASE("Linear computes W x + b and its gradients") {
  bcpo::Rng rng(1);
  bcpo::nn::Linear<double> layer(5, 3, rng);
  const MatrixD x = random_matrix(5, 4, rng);
  const MatrixD y = layer.forward(x);
  const MatrixD expected = (layer.weight().value * x).colwise() + layer.bias().value.col(0);
  CHECK((y - expected).norm() < 1e-12);
  check_layer(layer, x, rng);
}

TEST_CASE("Linear is initialised like PyTorch: uniform within 1/sqrt(fan_in)") {
  bcpo::Rng rng(2);
  bcpo::nn::Linear<float> layer(64, 256, rng);
  const float bound = 1.0f / 8.0f;
  CHECK(layer.weight().value.maxCoeff() <= bound);
  CHECK(layer.weight().value.minCoeff() >= -bound);
  CHECK(layer.weight().value.maxCoeff() > 0.95f * bound);  // fills the whole interval
  CHECK(layer.bias().value.cwiseAbs().maxCoeff() <= bound);
  // Variance of U(-b, b) is b^2 / 3.
  const double var = layer.weight().value.array().square().mean();
  CHECK(var == Approx(bound * bound / 3.0).epsilon(0.05));
}

TEST_CASE("Linear gradients accumulate across backward calls and respect the options") {
  bcpo::Rng rng(3);
  bcpo::nn::Linear<double> layer(3, 2, rng);
  const MatrixD x = random_matrix(3, 5, rng);
  const MatrixD g = random_matrix(2, 5, rng);
  layer.forward(x);
  layer.backward(g, {});
  const MatrixD once = layer.weight().grad;
  layer.backward(g, {});
  CHECK((layer.weight().grad - 2 * once).norm() < 1e-12);
  layer.backward(g, {.need_input_grad = true, .accumulate_param_grads = false});
  CHECK((layer.weight().grad - 2 * once).norm() < 1e-12);  // untouched
}

TEST_CASE("LayerNorm normalises each sample and has correct gradients") {
  bcpo::Rng rng(4);
  bcpo::nn::LayerNorm<double> norm(6);
  const MatrixD x = random_matrix(6, 5, rng, 3.0);
  const MatrixD y = norm.forward(x);
  for (Eigen::Index b = 0; b < 5; ++b) {
    CHECK(y.col(b).mean() == Approx(0).margin(1e-12));
    const double var = (y.col(b).array() - y.col(b).mean()).square().mean();
    CHECK(var == Approx(1.0).epsilon(1e-4));  // eps = 1e-5 shrinks it a little
  }
  // Non-trivial gain and bias, so their gradients are exercised away from the initial values.
  for (auto* p : norm.parameters())
    p->value += random_matrix(6, 1, rng, 0.5);
  check_layer(norm, x, rng);
}

TEST_CASE("activations: values and gradients") {
  bcpo::Rng rng(5);
  // Keep ReLU inputs away from its kink at 0.
  MatrixD x = random_matrix(4, 6, rng, 2.0);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (std::abs(x.data()[i]) < 1e-3)
      x.data()[i] = 0.5;
  }
  for (auto kind : {Activation::identity, Activation::relu, Activation::tanh, Activation::gelu}) {
    INFO(bcpo::nn::to_string(kind));
    bcpo::nn::ActivationLayer<double> layer(kind, 4);
    check_layer(layer, x, rng);
  }
  bcpo::nn::ActivationLayer<double> gelu(Activation::gelu, 1);
  MatrixD point(1, 3);
  point << -1.0, 0.0, 2.0;
  const MatrixD y = gelu.forward(point);
  // Exact (erf) GeLU values.
  CHECK(y(0, 0) == Approx(-0.15865525393145707).epsilon(1e-12));
  CHECK(y(0, 1) == 0.0);
  CHECK(y(0, 2) == Approx(1.9544997361036416).epsilon(1e-12));
  CHECK_THROWS_WITH(bcpo::nn::parse_activation("swish"), Catch::Contains("relu, tanh, gelu"));
}

TEST_CASE("an MLP with LayerNorm and GeLU (the encoder trunk) has correct gradients") {
  bcpo::Rng rng(6);
  bcpo::nn::MlpSpec spec{.input_dim = 7,
                         .hidden = {9, 8, 5},
                         .output_dim = 4,
                         .norm = bcpo::nn::Norm::layernorm,
                         .activation = Activation::gelu};
  bcpo::nn::Mlp<double> mlp(spec, rng);
  CHECK(mlp.layers().size() == 3 * 3 + 1);
  MatrixD x = random_matrix(7, 6, rng);
  const MatrixD c = random_matrix(4, 6, rng);
  const auto loss = [&] { return (mlp.forward(x).array() * c.array()).sum(); };
  bcpo::nn::zero_grad(mlp.parameters());
  mlp.forward(x);
  const MatrixD grad_x = mlp.backward(c);
  CHECK(relative_error(grad_x, numeric_gradient(x, loss)) < 1e-6);
  for (auto* p : mlp.parameters()) {
    INFO(p->name);
    CHECK(relative_error(p->grad, numeric_gradient(p->value, loss)) < 1e-6);
  }
}

TEST_CASE("an MLP with ReLU and a tanh output has correct gradients") {
  bcpo::Rng rng(7);
  bcpo::nn::MlpSpec spec{.input_dim = 4,
                         .hidden = {16, 16},
                         .output_dim = 3,
                         .norm = bcpo::nn::Norm::none,
                         .activation = Activation::relu,
                         .output_activation = Activation::tanh};
  bcpo::nn::Mlp<double> mlp(spec, rng);
  MatrixD x = random_matrix(4, 5, rng);
  const MatrixD c = random_matrix(3, 5, rng);
  const auto loss = [&] { return (mlp.forward(x).array() * c.array()).sum(); };
  bcpo::nn::zero_grad(mlp.parameters());
  mlp.forward(x);
  const MatrixD grad_x = mlp.backward(c);
  CHECK(relative_error(grad_x, numeric_gradient(x, loss)) < 1e-6);
  for (auto* p : mlp.parameters()) {
    INFO(p->name);
    CHECK(relative_error(p->grad, numeric_gradient(p->value, loss)) < 1e-6);
  }
  CHECK(mlp.num_parameters() == (4 * 16 + 16) + (16 * 16 + 16) + (16 * 3 + 3));
  CHECK(mlp.forward_flops_per_sample() == 2.0 * (4 * 16 + 16 * 16 + 16 * 3));
}

TEST_CASE("input-gradient-only backward leaves parameter gradients alone") {
  bcpo::Rng rng(8);
  bcpo::nn::Mlp<double> mlp({.input_dim = 3, .hidden = {8}, .output_dim = 1}, rng);
  const MatrixD x = random_matrix(3, 4, rng);
  const MatrixD g = MatrixD::Ones(1, 4);
  bcpo::nn::zero_grad(mlp.parameters());
  mlp.forward(x);
  const MatrixD full = mlp.backward(g);
  bcpo::nn::zero_grad(mlp.parameters());
  mlp.forward(x);
  const MatrixD only = mlp.backward(g, {.need_input_grad = true, .accumulate_param_grads = false});
  CHECK((full - only).norm() < 1e-12);
  for (auto* p : mlp.parameters())
    CHECK(p->grad.norm() == 0.0);
}

TEST_CASE("an MLP refuses input of the wrong size") {
  bcpo::Rng rng(9);
  bcpo::nn::Mlp<float> mlp({.input_dim = 3, .hidden = {8}, .output_dim = 1}, rng);
  CHECK_THROWS_WITH(mlp.forward(bcpo::nn::Matrix<float>::Zero(4, 2)),
                    Catch::Contains("input has 4 rows, expected 3"));
}

TEST_CASE("infer gives the forward result and leaves the training caches alone") {
  bcpo::Rng rng(10);
  bcpo::nn::Mlp<double> mlp({.input_dim = 5,
                             .hidden = {12, 7},
                             .output_dim = 3,
                             .norm = bcpo::nn::Norm::layernorm,
                             .activation = Activation::gelu},
                            rng);
  const MatrixD x = random_matrix(5, 8, rng);
  const MatrixD y = mlp.forward(x);
  MatrixD inferred;
  const MatrixD single = x.col(2);
  mlp.infer(single, inferred);
  CHECK((inferred - y.col(2)).norm() < 1e-12);
  mlp.infer(x, inferred);
  CHECK((inferred - y).norm() < 1e-12);
  // The backward pass still sees the batch of 8 from forward.
  const MatrixD g = MatrixD::Ones(3, 8);
  CHECK(mlp.backward(g).cols() == 8);
}

namespace {
// backward_columns at `columns` must equal the full input gradient for a grad_out that is zero
// at every other column, and leave the parameter gradients alone.
template <typename T>
void check_backward_columns(bcpo::nn::Mlp<T>& mlp, Eigen::Index batch, double tolerance,
                            bcpo::Rng& rng) {
  using Mat = bcpo::nn::Matrix<T>;
  const Mat x = random_matrix(mlp.spec().input_dim, batch, rng).template cast<T>();
  const std::vector<Eigen::Index> columns{1, 2, batch - 3, batch - 1};
  const Mat grad_subset = random_matrix(mlp.spec().output_dim, 4, rng).template cast<T>();
  Mat grad_full = Mat::Zero(mlp.spec().output_dim, batch);
  for (std::size_t c = 0; c < columns.size(); ++c)
    grad_full.col(columns[c]) = grad_subset.col(static_cast<Eigen::Index>(c));
  for (auto* p : mlp.parameters())
    p->grad.setZero();
  mlp.forward(x);
  const Mat full =
      mlp.backward(grad_full, {.need_input_grad = true, .accumulate_param_grads = false});
  // Twice, so the second call runs on buffers the first one sized.
  for (int repeat = 0; repeat < 2; ++repeat) {
    const Mat subset = mlp.backward_columns(grad_subset, columns);
    REQUIRE(subset.rows() == mlp.spec().input_dim);
    REQUIRE(subset.cols() == 4);
    for (std::size_t c = 0; c < columns.size(); ++c) {
      INFO("column " << columns[c]);
      CHECK((subset.col(static_cast<Eigen::Index>(c)) - full.col(columns[c])).norm() <=
            tolerance * (1 + full.col(columns[c]).norm()));
    }
  }
  for (auto* p : mlp.parameters())
    CHECK(p->grad.isZero());
  const Mat wrong = Mat::Zero(mlp.spec().output_dim, 3);
  CHECK_THROWS_WITH(mlp.backward_columns(wrong, columns),
                    Catch::Contains("backward_columns got a"));
}
}  // namespace

TEST_CASE("backward through a subset of columns equals the full backward there") {
  bcpo::Rng rng(11);
  SECTION("fused ReLU (the critics), float, on the layers' kernel") {
    bcpo::nn::MlpSpec spec{.input_dim = 23, .hidden = {256, 256}, .output_dim = 1};
    bcpo::nn::Mlp<float> mlp(spec, rng);
    check_backward_columns(mlp, 128, 1e-5, rng);
  }
  SECTION("LayerNorm and GeLU, then a tanh head") {
    bcpo::nn::MlpSpec spec{.input_dim = 7,
                           .hidden = {9, 5},
                           .output_dim = 3,
                           .norm = bcpo::nn::Norm::layernorm,
                           .activation = Activation::gelu,
                           .output_activation = Activation::tanh};
    bcpo::nn::Mlp<double> mlp(spec, rng);
    check_backward_columns(mlp, 10, 1e-12, rng);
  }
  SECTION("fused tanh and GeLU") {
    for (auto activation : {Activation::tanh, Activation::gelu}) {
      bcpo::nn::MlpSpec spec{
          .input_dim = 4, .hidden = {6}, .output_dim = 2, .activation = activation};
      bcpo::nn::Mlp<double> mlp(spec, rng);
      check_backward_columns(mlp, 8, 1e-12, rng);
    }
  }
}

TEST_CASE("copy_rows_into writes exactly its rows, on either side of the vector width", "[nn]") {
  bcpo::Rng rng(3);
  for (Eigen::Index rows : {0, 1, 3, 15, 16, 17, 40})
    for (Eigen::Index first : {0, 2}) {
      INFO("rows " << rows << ", first row " << first);
      Eigen::MatrixXf src(rows + 1, 9);
      for (Eigen::Index i = 0; i < src.size(); ++i)
        src.data()[i] = static_cast<float>(rng.normal());
      Eigen::MatrixXf dst = Eigen::MatrixXf::Constant(first + rows + 3, 9, 7.0f);
      Eigen::MatrixXf expected = dst;
      expected.middleRows(first, rows) = src.topRows(rows);
      bcpo::nn::copy_rows_into(src.topRows(rows), dst, first);  // a block: outer stride rows + 1
      CHECK((dst.array() == expected.array()).all());
    }
  Eigen::MatrixXf dst(4, 3);
  CHECK_THROWS_WITH(bcpo::nn::copy_rows_into(Eigen::MatrixXf::Ones(3, 3), dst, 2),
                    Catch::Contains("a 3x3 block does not fit rows 2.. of a 4x3 matrix"));
  CHECK_THROWS(bcpo::nn::copy_rows_into(Eigen::MatrixXf::Ones(2, 2), dst, 0));
}

// The ReLU layer's backward pass in float has its own vector loop: it must give the bits of
// Eigen's select() (y > 0 ? grad : +0; a NaN or infinite gradient where the unit is off is
// dropped, not multiplied by zero), whole and by columns, with a batch that leaves a tail.
TEST_CASE("a float ReLU layer's backward pass matches select() bit for bit", "[nn]") {
  bcpo::Rng rng(21);
  bcpo::nn::Linear<float> layer(5, 7, rng, "relu", bcpo::nn::Activation::relu);
  Eigen::MatrixXf x(5, 13);
  for (Eigen::Index i = 0; i < x.size(); ++i)
    x.data()[i] = static_cast<float>(rng.normal());
  const Eigen::MatrixXf y = layer.forward(x);
  REQUIRE((y.array() == 0.0f).any());
  REQUIRE((y.array() > 0.0f).any());
  Eigen::MatrixXf grad(7, 13);
  for (Eigen::Index i = 0; i < grad.size(); ++i)
    grad.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index i = 0; i < grad.size(); ++i) {
    if (y.data()[i] <= 0.0f) {
      grad.data()[i] = std::numeric_limits<float>::quiet_NaN();  // must not reach anything
      break;
    }
  }
  const Eigen::MatrixXf masked = (y.array() > 0.0f).select(grad, 0.0f);
  Eigen::MatrixXf expected_input(5, 13);
  bcpo::nn::fast_gemm::multiply_transposed_lhs(layer.weight().value, masked, expected_input);
  Eigen::MatrixXf expected_weight = Eigen::MatrixXf::Zero(7, 5);
  bcpo::nn::fast_gemm::add_multiply_transposed_rhs(masked, x, expected_weight);

  layer.weight().grad.setZero();
  layer.bias().grad.setZero();
  const Eigen::MatrixXf input_grad = layer.backward(grad, {});
  CHECK(std::memcmp(input_grad.data(), expected_input.data(), sizeof(float) * 65) == 0);
  CHECK(std::memcmp(layer.weight().grad.data(), expected_weight.data(), sizeof(float) * 35) == 0);
  const Eigen::VectorXf expected_bias = masked.rowwise().sum();
  CHECK(std::memcmp(layer.bias().grad.data(), expected_bias.data(), sizeof(float) * 7) == 0);

  const std::vector<Eigen::Index> columns{12, 0, 5};
  Eigen::MatrixXf column_grads(7, 3), column_masked(7, 3);
  for (int c = 0; c < 3; ++c) {
    column_grads.col(c) = grad.col(columns[c]);
    column_masked.col(c) = masked.col(columns[c]);
  }
  const Eigen::MatrixXf by_columns = layer.backward_columns(column_grads, columns);
  Eigen::MatrixXf expected_columns(5, 3);
  bcpo::nn::fast_gemm::multiply_transposed_lhs(layer.weight().value, column_masked,
                                               expected_columns);
  CHECK(std::memcmp(by_columns.data(), expected_columns.data(), sizeof(float) * 15) == 0);
}

// Mlp::backward applies a hidden ReLU's derivative as the layer above stores dL/dx (no pass of
// its own): its results must be the bits of the layers' own backward passes one after another.
TEST_CASE("an MLP's chained backward passes equal its layers' own, bit for bit", "[nn]") {
  for (const Activation activation : {Activation::relu, Activation::tanh})
    for (const Eigen::Index width : {8, 64, 70})
      for (const Eigen::Index batch : {9, 100}) {
        INFO("activation " << bcpo::nn::to_string(activation) << ", width " << width << ", batch "
                           << batch);
        const bcpo::nn::MlpSpec spec{4, {width, width, width}, 2, bcpo::nn::Norm::none, activation};
        bcpo::Rng init_a(5), init_b(5), data(6);
        bcpo::nn::Mlp<float> chained(spec, init_a, "mlp"), by_layer(spec, init_b, "mlp");
        Eigen::MatrixXf x(4, batch), grad(2, batch);
        for (Eigen::Index i = 0; i < x.size(); ++i)
          x.data()[i] = static_cast<float>(data.normal());
        for (Eigen::Index i = 0; i < grad.size(); ++i)
          grad.data()[i] = static_cast<float>(data.normal());
        chained.forward(x);
        by_layer.forward(x);
        const Eigen::MatrixXf input_grad = chained.backward(grad);
        const Eigen::MatrixXf* g = &grad;
        auto& layers = by_layer.layers();
        for (std::size_t i = layers.size(); i-- > 0;)
          g = &layers[i]->backward(*g, {});
        CHECK(std::memcmp(input_grad.data(), g->data(), sizeof(float) * g->size()) == 0);
        const auto mine = chained.parameters();
        const auto theirs = by_layer.parameters();
        REQUIRE(mine.size() == theirs.size());
        for (std::size_t p = 0; p < mine.size(); ++p) {
          INFO(mine[p]->name);
          CHECK(std::memcmp(mine[p]->grad.data(), theirs[p]->grad.data(),
                            sizeof(float) * mine[p]->grad.size()) == 0);
        }
        // backward_columns, chained the same way, through some columns in another order
        const std::vector<Eigen::Index> columns{batch - 1, 0, 3, batch / 2, 5, 1, 2, 7, 4};
        const auto count = static_cast<Eigen::Index>(columns.size());
        const Eigen::MatrixXf column_grad = grad.leftCols(count);
        const Eigen::MatrixXf chained_columns = chained.backward_columns(column_grad, columns);
        std::optional<bcpo::nn::ConstMatrixView<float>> h(column_grad);
        for (std::size_t i = layers.size(); i-- > 0;) {
          bcpo::nn::ConstMatrixView<float> next = layers[i]->backward_columns(*h, columns);
          h.emplace(next);
        }
        const Eigen::MatrixXf layer_columns = *h;
        CHECK(std::memcmp(chained_columns.data(), layer_columns.data(),
                          sizeof(float) * layer_columns.size()) == 0);
      }
}
