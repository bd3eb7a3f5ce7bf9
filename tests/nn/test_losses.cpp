#include <catch2/catch.hpp>

#include <cmath>
#include <functional>

#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"
#include "bcpo/nn/losses.hpp"
#include "bcpo/rng.hpp"
#include "gradcheck.hpp"

namespace {

using bcpo::Rng;
using bcpo::nn::Matrix;
using bcpo::nn::Vector;
using MatrixD = Matrix<double>;
using VectorD = Vector<double>;
using MatrixF = Matrix<float>;
using VectorF = Vector<float>;

constexpr double kPi = 3.14159265358979323846;
constexpr double kGradTol = 1e-6;
constexpr double kFloatTol = 1e-4;

MatrixD uniform(Rng& rng, Eigen::Index rows, Eigen::Index cols, double low, double high) {
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = rng.uniform(low, high);
  return m;
}

VectorD uniform_vector(Rng& rng, Eigen::Index n, double low, double high) {
  VectorD v(n);
  for (Eigen::Index i = 0; i < n; ++i)
    v(i) = rng.uniform(low, high);
  return v;
}

void check_gradient(const char* what, const MatrixD& analytic, MatrixD& x,
                    const std::function<double()>& loss) {
  const MatrixD numeric = bcpo::test::numeric_gradient(x, loss);
  const double error = bcpo::test::relative_error(analytic, numeric);
  CAPTURE(what, analytic.norm(), numeric.norm());
  REQUIRE(analytic.rows() == x.rows());
  REQUIRE(analytic.cols() == x.cols());
  CHECK(numeric.norm() > 1e-3);  // the check is not vacuous
  CHECK(error < kGradTol);
}

template <typename A, typename B>
double float_vs_double(const A& f, const B& d) {
  const MatrixD fd = f.template cast<double>();
  const MatrixD dd = d;
  return (fd - dd).norm() / std::max(dd.norm(), 1e-300);
}

double float_vs_double(float f, double d) {
  return std::abs(f - d) / std::abs(d);
}

// Residuals with |x| in [0.2, 0.8] * delta or [1.25, 2.5] * delta, random sign: away from the
// kink of the Huber loss at |x| = delta.
MatrixD huber_residuals(Rng& rng, Eigen::Index rows, Eigen::Index cols, double delta) {
  MatrixD x(rows, cols);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double magnitude = rng.uniform() < 0.5 ? rng.uniform(0.2, 0.8) : rng.uniform(1.25, 2.5);
    x.data()[i] = (rng.uniform() < 0.5 ? -1.0 : 1.0) * magnitude * delta;
  }
  return x;
}

// Unit columns.
MatrixD unit_columns(Rng& rng, Eigen::Index d, Eigen::Index n) {
  MatrixD m(d, n);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = rng.normal();
  m.colwise().normalize();
  return m;
}

// InfoNCE from its definition, in float64, with the naive softmax (moderate logits only).
double info_nce_reference(const MatrixD& a, const MatrixD& p, double temperature,
                          const VectorD* weights) {
  const Eigen::Index n = a.cols();
  double loss = 0.0;
  for (Eigen::Index b = 0; b < n; ++b) {
    double sum = 0.0;
    for (Eigen::Index j = 0; j < n; ++j)
      sum += std::exp(a.col(b).dot(p.col(j)) / temperature);
    const double ce = -std::log(std::exp(a.col(b).dot(p.col(b)) / temperature) / sum);
    loss += (weights ? (*weights)(b) : 1.0) * ce;
  }
  return loss / static_cast<double>(n);
}

}  // namespace

using namespace bcpo::nn;

TEST_CASE("mse_loss values, unweighted and weighted") {
  Rng rng(21);
  const MatrixD pred = uniform(rng, 3, 5, -1.0, 1.0), target = uniform(rng, 3, 5, -1.0, 1.0);
  MatrixD grad;
  const double loss = mse_loss(pred, target, grad);
  CHECK(loss == Approx((pred - target).array().square().mean()).epsilon(1e-14));

  const VectorD ones = VectorD::Ones(5);
  CHECK(mse_loss(pred, target, grad, &ones) == Approx(loss).epsilon(1e-14));

  const VectorD w = uniform_vector(rng, 5, 0.2, 2.0);
  double expected = 0.0;
  for (Eigen::Index b = 0; b < 5; ++b)
    expected += w(b) * (pred.col(b) - target.col(b)).squaredNorm() / 3.0;
  expected /= 5.0;
  CHECK(mse_loss(pred, target, grad, &w) == Approx(expected).epsilon(1e-14));

  // A hand case: residuals 1 and -3 in one sample, 2 and 0 in the other: (1 + 9 + 4 + 0) / 4.
  MatrixD p2(2, 2), t2 = MatrixD::Zero(2, 2);
  p2 << 1, 2, -3, 0;
  CHECK(mse_loss(p2, t2, grad) == Approx(3.5).epsilon(1e-15));
  CHECK(mse_loss(p2, p2, grad) == 0.0);
  CHECK(grad.isZero(0.0));
}

TEST_CASE("mse_loss gradient matches finite differences, unweighted and weighted") {
  Rng rng(22);
  MatrixD pred = uniform(rng, 4, 6, -1.0, 1.0);
  const MatrixD target = uniform(rng, 4, 6, -1.0, 1.0);
  const VectorD w = uniform_vector(rng, 6, 0.2, 2.0);
  MatrixD grad, scratch;
  for (const VectorD* weights : {static_cast<const VectorD*>(nullptr), &w}) {
    CAPTURE(weights != nullptr);
    mse_loss(pred, target, grad, weights);
    check_gradient("pred", grad, pred, [&] { return mse_loss(pred, target, scratch, weights); });
  }
}

TEST_CASE("huber_loss values") {
  MatrixD grad;
  // delta = 1, residuals 0.5, -2, 3: 0.125, 1.5, 2.5, averaged over 3 dims.
  MatrixD pred(3, 1), target = MatrixD::Zero(3, 1);
  pred << 0.5, -2.0, 3.0;
  CHECK(huber_loss(pred, target, 1.0, grad) == Approx((0.125 + 1.5 + 2.5) / 3).epsilon(1e-15));
  CHECK(grad(0) == Approx(0.5 / 3));
  CHECK(grad(1) == Approx(-1.0 / 3));
  CHECK(grad(2) == Approx(1.0 / 3));
  // delta = 0.5, residual 2: 0.5 (2 - 0.25).
  const MatrixD three = MatrixD::Constant(1, 1, 3.0), zero = MatrixD::Zero(1, 1);
  CHECK(huber_loss(three, zero, 0.5, grad) == Approx(0.5 * (3.0 - 0.25)).epsilon(1e-15));

  // Inside the quadratic zone everywhere it is half the MSE.
  Rng rng(23);
  const MatrixD p = uniform(rng, 3, 5, -1.0, 1.0), t = uniform(rng, 3, 5, -1.0, 1.0);
  const VectorD w = uniform_vector(rng, 5, 0.2, 2.0);
  MatrixD g2;
  CHECK(huber_loss(p, t, 10.0, grad) == Approx(0.5 * mse_loss(p, t, g2)).epsilon(1e-14));
  CHECK(huber_loss(p, t, 10.0, grad, &w) == Approx(0.5 * mse_loss(p, t, g2, &w)).epsilon(1e-14));
  CHECK(grad.isApprox(0.5 * g2, 1e-14));
}

TEST_CASE("huber_loss gradient matches finite differences on both sides of the kink") {
  Rng rng(24);
  const double delta = 0.7;
  const MatrixD target = uniform(rng, 4, 6, -1.0, 1.0);
  MatrixD pred = target + huber_residuals(rng, 4, 6, delta);
  const MatrixD residual = pred - target;
  REQUIRE((residual.array().abs() < delta).any());
  REQUIRE((residual.array().abs() > delta).any());
  const VectorD w = uniform_vector(rng, 6, 0.2, 2.0);
  MatrixD grad, scratch;
  for (const VectorD* weights : {static_cast<const VectorD*>(nullptr), &w}) {
    CAPTURE(weights != nullptr);
    huber_loss(pred, target, delta, grad, weights);
    check_gradient("pred", grad, pred,
                   [&] { return huber_loss(pred, target, delta, scratch, weights); });
  }
}

TEST_CASE("gaussian_nll_loss values") {
  MatrixD gm, gs;
  // 1-D: target 1.5, mean 0.5, std 2: 0.5 (1/2)^2 + log 2 + 0.5 log(2 pi).
  MatrixD mean(1, 1), log_std(1, 1), target(1, 1);
  mean << 0.5;
  log_std << std::log(2.0);
  target << 1.5;
  CHECK(gaussian_nll_loss(mean, log_std, target, gm, gs) ==
        Approx(0.125 + std::log(2.0) + 0.5 * std::log(2 * kPi)).epsilon(1e-14));

  // Summed over dims, averaged over samples: minus the mean of gaussian_log_prob.
  Rng rng(25);
  const MatrixD m = uniform(rng, 3, 5, -1.0, 1.0), ls = uniform(rng, 3, 5, -0.7, 0.5);
  const MatrixD t = uniform(rng, 3, 5, -2.0, 2.0);
  const VectorD w = uniform_vector(rng, 5, 0.2, 2.0);
  VectorD log_prob;
  gaussian_log_prob(t, m, ls, log_prob);
  CHECK(gaussian_nll_loss(m, ls, t, gm, gs) == Approx(-log_prob.mean()).epsilon(1e-14));
  CHECK(gaussian_nll_loss(m, ls, t, gm, gs, &w) == Approx(-w.dot(log_prob) / 5.0).epsilon(1e-14));
}

TEST_CASE("gaussian_nll_loss gradients w.r.t. mean and log_std, unweighted and weighted") {
  Rng rng(26);
  MatrixD mean = uniform(rng, 3, 7, -1.0, 1.0), log_std = uniform(rng, 3, 7, -0.7, 0.5);
  const MatrixD target = uniform(rng, 3, 7, -2.0, 2.0);
  const VectorD w = uniform_vector(rng, 7, 0.2, 2.0);
  MatrixD gm, gs, s1, s2;
  for (const VectorD* weights : {static_cast<const VectorD*>(nullptr), &w}) {
    CAPTURE(weights != nullptr);
    gaussian_nll_loss(mean, log_std, target, gm, gs, weights);
    const auto loss = [&] { return gaussian_nll_loss(mean, log_std, target, s1, s2, weights); };
    check_gradient("mean", gm, mean, loss);
    check_gradient("log_std", gs, log_std, loss);
  }
}

TEST_CASE("info_nce_loss matches its definition and writes the logits") {
  Rng rng(27);
  const MatrixD a = uniform(rng, 4, 6, -1.0, 1.0), p = uniform(rng, 4, 6, -1.0, 1.0);
  const VectorD w = uniform_vector(rng, 6, 0.2, 2.0);
  MatrixD ga, gp, logits;
  double accuracy = -1.0;
  const double loss = info_nce_loss(a, p, 0.5, ga, gp, nullptr, &accuracy, &logits);
  CHECK(loss == Approx(info_nce_reference(a, p, 0.5, nullptr)).epsilon(1e-13));
  REQUIRE(logits.rows() == 6);
  REQUIRE(logits.cols() == 6);
  CHECK(logits.isApprox(a.transpose() * p / 0.5, 1e-14));
  Eigen::Index correct = 0;
  for (Eigen::Index b = 0; b < 6; ++b) {
    Eigen::Index arg = 0;
    logits.row(b).maxCoeff(&arg);
    correct += arg == b;
  }
  CHECK(accuracy == Approx(static_cast<double>(correct) / 6.0));

  const VectorD ones = VectorD::Ones(6);
  CHECK(info_nce_loss(a, p, 0.5, ga, gp, &ones) == Approx(loss).epsilon(1e-14));
  CHECK(info_nce_loss(a, p, 0.5, ga, gp, &w) ==
        Approx(info_nce_reference(a, p, 0.5, &w)).epsilon(1e-13));
}

TEST_CASE("info_nce_loss on matched, unrelated and mismatched pairs") {
  MatrixD ga, gp;
  double accuracy = -1.0;
  SECTION("identical well-separated anchors and positives: loss near 0, accuracy 1") {
    const MatrixD a = MatrixD::Identity(8, 8);
    const double loss = info_nce_loss(a, a, 0.05, ga, gp, nullptr, &accuracy);
    CHECK(loss >= 0.0);
    CHECK(loss < 1e-6);  // log(1 + 7 exp(-20))
    CHECK(accuracy == 1.0);
  }
  SECTION("random unrelated anchors and positives: loss near log(B)") {
    Rng rng(28);
    const Eigen::Index n = 64;
    const MatrixD a = unit_columns(rng, 64, n), p = unit_columns(rng, 64, n);
    const double loss = info_nce_loss(a, p, 1.0, ga, gp, nullptr, &accuracy);
    CHECK(std::abs(loss - std::log(static_cast<double>(n))) < 0.05);
    CHECK(accuracy < 0.2);
  }
  SECTION("some rows pick the wrong positive: accuracy counts the right ones") {
    // Anchor 2 points at positive 0.
    MatrixD a = MatrixD::Identity(3, 3), p = MatrixD::Identity(3, 3);
    a.col(2) << 1.0, 0.0, 0.5;
    info_nce_loss(a, p, 1.0, ga, gp, nullptr, &accuracy);
    CHECK(accuracy == Approx(2.0 / 3.0));
  }
  SECTION("huge logits stay finite (log-sum-exp with the max subtracted)") {
    // Logits of 1000 where exp overflows; each positive is a cyclic shift of its anchor, so
    // every row's positive has logit 0 and one negative has logit 1000: loss = 1000.
    const MatrixD a = MatrixD::Identity(4, 4);
    MatrixD p(4, 4);
    for (Eigen::Index b = 0; b < 4; ++b)
      p.col(b) = a.col((b + 1) % 4);
    const double loss = info_nce_loss(a, p, 1e-3, ga, gp, nullptr, &accuracy);
    REQUIRE(std::isfinite(loss));
    CHECK(loss == Approx(1000.0).epsilon(1e-12));
    CHECK(accuracy == 0.0);
    CHECK(ga.allFinite());
    CHECK(gp.allFinite());
  }
}

TEST_CASE("info_nce_loss gradients w.r.t. anchors and positives, unweighted and weighted") {
  Rng rng(29);
  MatrixD a = uniform(rng, 4, 6, -1.0, 1.0), p = uniform(rng, 4, 6, -1.0, 1.0);
  const VectorD w = uniform_vector(rng, 6, 0.2, 2.0);
  MatrixD ga, gp, s1, s2;
  for (const double temperature : {0.5, 2.0}) {
    for (const VectorD* weights : {static_cast<const VectorD*>(nullptr), &w}) {
      CAPTURE(temperature, weights != nullptr);
      info_nce_loss(a, p, temperature, ga, gp, weights);
      const auto loss = [&] { return info_nce_loss(a, p, temperature, s1, s2, weights); };
      check_gradient("anchors", ga, a, loss);
      check_gradient("positives", gp, p, loss);
    }
  }
}

TEST_CASE("float32 losses agree with float64 on the same inputs") {
  Rng rng(30);
  const MatrixD x = uniform(rng, 5, 8, -1.0, 1.0), y = uniform(rng, 5, 8, -1.0, 1.0);
  const MatrixD ls = uniform(rng, 5, 8, -0.7, 0.5);
  const MatrixD y_huber = x + huber_residuals(rng, 5, 8, 0.7);
  const VectorD w = uniform_vector(rng, 8, 0.2, 2.0);
  const MatrixF xf = x.cast<float>(), yf = y.cast<float>(), lsf = ls.cast<float>();
  const MatrixF yhf = y_huber.cast<float>();
  const VectorF wf = w.cast<float>();
  MatrixD g1, g2, logits;
  MatrixF f1, f2, logits_f;
  for (const bool weighted : {false, true}) {
    CAPTURE(weighted);
    const VectorD* wd = weighted ? &w : nullptr;
    const VectorF* wff = weighted ? &wf : nullptr;

    CHECK(float_vs_double(mse_loss(xf, yf, f1, wff), mse_loss(x, y, g1, wd)) < kFloatTol);
    CHECK(float_vs_double(f1, g1) < kFloatTol);

    CHECK(float_vs_double(huber_loss(xf, yhf, 0.7f, f1, wff), huber_loss(x, y_huber, 0.7, g1, wd)) <
          kFloatTol);
    CHECK(float_vs_double(f1, g1) < kFloatTol);

    CHECK(float_vs_double(gaussian_nll_loss(xf, lsf, yf, f1, f2, wff),
                          gaussian_nll_loss(x, ls, y, g1, g2, wd)) < kFloatTol);
    CHECK(float_vs_double(f1, g1) < kFloatTol);
    CHECK(float_vs_double(f2, g2) < kFloatTol);

    float acc_f = -1.0f;
    double acc = -1.0;
    CHECK(float_vs_double(info_nce_loss(xf, yf, 0.5f, f1, f2, wff, &acc_f, &logits_f),
                          info_nce_loss(x, y, 0.5, g1, g2, wd, &acc, &logits)) < kFloatTol);
    CHECK(float_vs_double(f1, g1) < kFloatTol);
    CHECK(float_vs_double(f2, g2) < kFloatTol);
    CHECK(float_vs_double(logits_f, logits) < kFloatTol);
    CHECK(static_cast<double>(acc_f) == Approx(acc));
  }
}

TEST_CASE("losses reuse outputs of the right shape (no reallocation)") {
  Rng rng(31);
  const MatrixD x = uniform(rng, 4, 6, -1.0, 1.0), y = uniform(rng, 4, 6, -1.0, 1.0);
  const MatrixD ls = uniform(rng, 4, 6, -0.7, 0.5);
  const VectorD w = uniform_vector(rng, 6, 0.2, 2.0);
  MatrixD g1(4, 6), g2(4, 6), logits(6, 6);
  const double* const p1 = g1.data();
  const double* const p2 = g2.data();
  const double* const pl = logits.data();
  const auto same = [&] { return g1.data() == p1 && g2.data() == p2 && logits.data() == pl; };
  double accuracy = 0.0;
  for (int round = 0; round < 2; ++round) {
    CAPTURE(round);
    mse_loss(x, y, g1, &w);
    CHECK(same());
    huber_loss(x, y, 0.5, g2);
    CHECK(same());
    gaussian_nll_loss(x, ls, y, g1, g2, &w);
    CHECK(same());
    info_nce_loss(x, y, 0.5, g1, g2, &w, &accuracy, &logits);
    CHECK(same());
  }
  // Outputs of another shape are resized.
  MatrixD wrong;
  mse_loss(x, y, wrong);
  CHECK(wrong.rows() == 4);
  CHECK(wrong.cols() == 6);
}

TEST_CASE("losses reject bad shapes and parameters") {
  const MatrixD a = MatrixD::Zero(3, 4), b = MatrixD::Zero(3, 5);
  const VectorD w5 = VectorD::Ones(5);
  MatrixD g1, g2;
  CHECK_THROWS_AS(mse_loss(a, b, g1), bcpo::Error);
  CHECK_THROWS_AS(mse_loss(a, a, g1, &w5), bcpo::Error);
  CHECK_THROWS_AS(huber_loss(a, b, 1.0, g1), bcpo::Error);
  CHECK_THROWS_AS(huber_loss(a, a, 0.0, g1), bcpo::Error);
  CHECK_THROWS_AS(gaussian_nll_loss(a, a, b, g1, g2), bcpo::Error);
  CHECK_THROWS_AS(gaussian_nll_loss(a, a, a, g1, g2, &w5), bcpo::Error);
  CHECK_THROWS_AS(info_nce_loss(a, b, 1.0, g1, g2), bcpo::Error);
  CHECK_THROWS_AS(info_nce_loss(a, a, 0.0, g1, g2), bcpo::Error);
  CHECK_THROWS_AS(info_nce_loss(a, a, 1.0, g1, g2, &w5), bcpo::Error);
  // An empty batch is a zero loss, not a NaN.
  const MatrixD empty(3, 0);
  CHECK(mse_loss(empty, empty, g1) == 0.0);
  CHECK(info_nce_loss(empty, empty, 1.0, g1, g2) == 0.0);
}
