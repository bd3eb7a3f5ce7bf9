#include <catch2/catch.hpp>

#include <cmath>

#include "bcpo/float_mode.hpp"
#include "bcpo/nn/optim.hpp"

using MatrixD = bcpo::nn::Matrix<double>;

TEST_CASE("Adam matches hand-computed steps with bias correction") {
  bcpo::nn::Parameter<double> p{"w", MatrixD::Constant(1, 2, 1.0), MatrixD::Zero(1, 2)};
  bcpo::nn::Adam<double> adam({&p}, {.lr = 0.1, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8});
  // Step 1 with g = (0.5, -2): m = 0.1 g, v = 0.001 g^2; mhat = g, vhat = g^2: the step is
  // lr * g / (|g| + eps) = lr * sign(g).
  p.grad << 0.5, -2.0;
  adam.step();
  CHECK(p.value(0, 0) == Approx(1.0 - 0.1 * 0.5 / (0.5 + 1e-8)).epsilon(1e-12));
  CHECK(p.value(0, 1) == Approx(1.0 + 0.1 * 2.0 / (2.0 + 1e-8)).epsilon(1e-12));
  // Step 2 with g = (1, 1), computed by hand.
  p.grad << 1.0, 1.0;
  const double w0 = p.value(0, 0);
  adam.step();
  const double m = 0.9 * (0.1 * 0.5) + 0.1 * 1.0;
  const double v = 0.999 * (0.001 * 0.25) + 0.001 * 1.0;
  const double mhat = m / (1 - 0.81);
  const double vhat = v / (1 - 0.999 * 0.999);
  CHECK(p.value(0, 0) == Approx(w0 - 0.1 * mhat / (std::sqrt(vhat) + 1e-8)).epsilon(1e-12));
  CHECK(adam.steps() == 2);
}

TEST_CASE("Adam minimises a quadratic") {
  bcpo::nn::Parameter<double> p{"x", MatrixD::Constant(3, 1, 5.0), MatrixD::Zero(3, 1)};
  bcpo::nn::Adam<double> adam({&p}, {.lr = 0.05});
  for (int i = 0; i < 2000; ++i) {
    p.grad = 2 * (p.value.array() - 1.0).matrix();  // d/dx (x - 1)^2
    adam.step();
  }
  CHECK((p.value.array() - 1.0).abs().maxCoeff() < 1e-3);
}

TEST_CASE("invalid Adam options are refused by name") {
  bcpo::nn::Parameter<float> p{"w", bcpo::nn::Matrix<float>::Zero(1, 1),
                               bcpo::nn::Matrix<float>::Zero(1, 1)};
  CHECK_THROWS_WITH(bcpo::nn::Adam<float>({&p}, {.lr = 0}), Catch::Contains("lr must be > 0"));
  CHECK_THROWS_WITH(bcpo::nn::Adam<float>({&p}, {.lr = 1e-3, .beta1 = 1.0}),
                    Catch::Contains("beta1"));
  CHECK_THROWS_WITH(bcpo::nn::Adam<float>({&p}, {.lr = 1e-3, .max_grad_norm = -1}),
                    Catch::Contains("max_grad_norm"));
}

TEST_CASE("global-norm clipping scales all gradients together, as PyTorch does") {
  bcpo::nn::Parameter<double> a{"a", MatrixD::Zero(1, 2), MatrixD(1, 2)};
  bcpo::nn::Parameter<double> b{"b", MatrixD::Zero(1, 1), MatrixD(1, 1)};
  a.grad << 3.0, 0.0;
  b.grad << 4.0;
  const double norm = bcpo::nn::clip_grad_norm<double>({&a, &b}, 1.0);
  CHECK(norm == Approx(5.0));
  CHECK(a.grad(0, 0) == Approx(3.0 / (5.0 + 1e-6)));
  CHECK(b.grad(0, 0) == Approx(4.0 / (5.0 + 1e-6)));
  // Below the limit nothing changes.
  const double small = bcpo::nn::clip_grad_norm<double>({&a, &b}, 10.0);
  CHECK(small == Approx(1.0).epsilon(1e-5));
  CHECK(b.grad(0, 0) == Approx(4.0 / (5.0 + 1e-6)));
}

TEST_CASE("Polyak averaging is exact") {
  bcpo::nn::Parameter<float> source{"w", bcpo::nn::Matrix<float>::Constant(2, 2, 1.0f), {}};
  bcpo::nn::Parameter<float> target{"w", bcpo::nn::Matrix<float>::Constant(2, 2, 3.0f), {}};
  bcpo::nn::polyak_update<float>({&source}, {&target}, 0.25f);
  CHECK(target.value(1, 1) == 0.75f * 3.0f + 0.25f * 1.0f);
  bcpo::nn::copy_parameters<float>({&source}, {&target});
  CHECK(target.value == source.value);
  bcpo::nn::Parameter<float> other{"v", bcpo::nn::Matrix<float>::Zero(3, 1), {}};
  CHECK_THROWS_WITH(bcpo::nn::polyak_update<float>({&source}, {&other}, 0.1f),
                    Catch::Contains("shapes"));
}

TEST_CASE(
    "Adam gives the same parameters with subnormals flushed, where its moments go subnormal") {
  if (!bcpo::can_flush_denormals()) {
    WARN("this build's CPU has no flush-to-zero mode: nothing to test");
    return;
  }
  // A dead unit's story: gradients that were normal, then exactly zero for good, so the first
  // moment decays through the subnormal range; and a gradient so small that its square (the
  // second moment's input) is subnormal from the start. The parameters stay bit for bit.
  using MatrixF = bcpo::nn::Matrix<float>;
  const auto gradient = [](int row, int col, int step) {
    switch (row) {
      case 0:
        return step < 50 ? 0.01f * static_cast<float>(col + 1) : 0.0f;  // then dead
      case 1:
        return 1e-21f * static_cast<float>(col + 1);
      case 2:
        return std::sin(0.01f * static_cast<float>(step + col));  // an ordinary one
      default:
        return step % 2 == 0 ? 1e-3f : -1e-3f;
    }
  };
  constexpr int kSteps = 3000;
  const auto train = [&](bool flush) {
    bcpo::nn::Parameter<float> p{"w", MatrixF::Constant(4, 8, 0.25f), MatrixF::Zero(4, 8)};
    bcpo::nn::Adam<float> adam({&p}, {.lr = 1e-3});
    for (int step = 0; step < kSteps; ++step) {
      const bcpo::FlushDenormals scope(flush);
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 8; ++c)
          p.grad(r, c) = gradient(r, c, step);
      }
      adam.step();
    }
    return MatrixF(p.value);
  };
  // The regime is real: the dead row's first moment and the tiny row's second moment pass
  // through subnormal values (the same recurrences, unflushed).
  float m_dead = 0, v_tiny = 0;
  bool m_went_subnormal = false, v_went_subnormal = false;
  for (int step = 0; step < kSteps; ++step) {
    m_dead = 0.9f * m_dead + 0.1f * gradient(0, 0, step);
    const float g = gradient(1, 0, step);
    v_tiny = 0.999f * v_tiny + 0.001f * g * g;
    m_went_subnormal |= std::fpclassify(m_dead) == FP_SUBNORMAL;
    v_went_subnormal |= std::fpclassify(v_tiny) == FP_SUBNORMAL;
  }
  REQUIRE(m_went_subnormal);
  REQUIRE(v_went_subnormal);
  const MatrixF plain = train(false);
  const MatrixF flushed = train(true);
  CHECK(plain.cwiseEqual(flushed).all());
}
