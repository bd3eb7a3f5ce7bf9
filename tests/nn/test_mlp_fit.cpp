// An MLP trained with Adam fits sin on [-3, 3]: the layers, the loss gradient and the optimizer
// working together.
#include <catch2/catch.hpp>

#include <cmath>

#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"

TEST_CASE("an MLP fits sin(x) on [-3, 3] to an MSE below 1e-3") {
  using MatrixF = bcpo::nn::Matrix<float>;
  bcpo::Rng rng(11);
  bcpo::nn::Mlp<float> mlp({.input_dim = 1,
                            .hidden = {64, 64},
                            .output_dim = 1,
                            .activation = bcpo::nn::Activation::tanh},
                           rng);
  bcpo::nn::Adam<float> adam(mlp.parameters(), {.lr = 3e-3});
  const int batch = 128;
  MatrixF x(1, batch), y(1, batch), grad(1, batch);
  for (int step = 0; step < 4000; ++step) {
    for (int b = 0; b < batch; ++b) {
      x(0, b) = static_cast<float>(rng.uniform(-3.0, 3.0));
      y(0, b) = std::sin(x(0, b));
    }
    adam.zero_grad();
    const MatrixF& pred = mlp.forward(x);
    grad = (2.0f / batch) * (pred - y);
    mlp.backward(grad, {.need_input_grad = false});
    adam.step();
  }
  MatrixF grid(1, 601);
  for (int i = 0; i < 601; ++i)
    grid(0, i) = -3.0f + 0.01f * static_cast<float>(i);
  const MatrixF pred = mlp.forward(grid);
  double mse = 0;
  for (int i = 0; i < 601; ++i)
    mse += std::pow(pred(0, i) - std::sin(grid(0, i)), 2);
  mse /= 601;
  INFO("mse " << mse);
  CHECK(mse < 1e-3);
}
