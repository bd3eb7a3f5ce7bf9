#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>

#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"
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
const double kHalfLog2Pi = 0.5 * std::log(2 * kPi);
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

MatrixD normal(Rng& rng, Eigen::Index rows, Eigen::Index cols) {
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = rng.normal();
  return m;
}

// Finite differences of `loss` w.r.t. `x` against the analytic gradient.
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

// ||a - b|| / ||b||: how far the float32 result is from the float64 one.
template <typename A, typename B>
double float_vs_double(const A& f, const B& d) {
  const MatrixD fd = f.template cast<double>();
  const MatrixD dd = d;
  return (fd - dd).norm() / std::max(dd.norm(), 1e-300);
}

MatrixF to_float(const MatrixD& m) {
  return m.cast<float>();
}
VectorF to_float(const VectorD& v) {
  return v.cast<float>();
}

// Random moderate Gaussian parameters, d x n.
struct Params {
  MatrixD mean, log_std;
  Params(Rng& rng, Eigen::Index d, Eigen::Index n)
      : mean(uniform(rng, d, n, -1.0, 1.0)), log_std(uniform(rng, d, n, -0.7, 0.5)) {}
};

}  // namespace

using namespace bcpo::nn;

TEST_CASE("standard_normal has mean 0 and variance 1 and is reproducible from the seed") {
  Rng rng(2024);
  MatrixD eps;
  standard_normal(rng, 200, 1000, eps);
  REQUIRE(eps.rows() == 200);
  REQUIRE(eps.cols() == 1000);
  const double mean = eps.mean();
  const double var = (eps.array() - mean).square().mean();
  // 200000 samples: the standard errors are about 0.0022 (mean) and 0.0032 (variance).
  CHECK(std::abs(mean) < 0.01);
  CHECK(std::abs(var - 1.0) < 0.015);
  CHECK(eps.allFinite());

  Rng again(2024), other(2025);
  MatrixD eps_again, eps_other;
  standard_normal(again, 200, 1000, eps_again);
  standard_normal(other, 200, 1000, eps_other);
  CHECK(eps_again == eps);
  CHECK(eps_other != eps);

  // The float instantiation draws the same stream, rounded.
  Rng as_float(2024);
  MatrixF eps_f;
  standard_normal(as_float, 200, 1000, eps_f);
  CHECK(eps_f == eps.cast<float>());

  // Successive calls continue the stream.
  Rng a(7), b(7);
  MatrixD first, second;
  standard_normal(a, 3, 4, first);
  standard_normal(a, 3, 4, second);
  MatrixD both;
  standard_normal(b, 3, 8, both);
  CHECK(both.leftCols(4) == first);
  CHECK(both.rightCols(4) == second);
}

TEST_CASE("gaussian_rsample is mean + exp(log_std) * eps") {
  Rng rng(1);
  const Params p(rng, 3, 5);
  const MatrixD eps = normal(rng, 3, 5);
  MatrixD z;
  gaussian_rsample(p.mean, p.log_std, eps, z);
  REQUIRE(z.rows() == 3);
  REQUIRE(z.cols() == 5);
  for (Eigen::Index i = 0; i < z.size(); ++i)
    CHECK(z.data()[i] ==
          Approx(p.mean.data()[i] + std::exp(p.log_std.data()[i]) * eps.data()[i]).epsilon(1e-14));
}

TEST_CASE("gaussian_log_prob matches hand-computed values") {
  // 1-D: z = 1.5, mean = 0.5, std = 2: -0.5 (1/2)^2 - log 2 - 0.5 log(2 pi).
  MatrixD z(1, 1), mean(1, 1), log_std(1, 1);
  z << 1.5;
  mean << 0.5;
  log_std << std::log(2.0);
  VectorD out;
  gaussian_log_prob(z, mean, log_std, out);
  REQUIRE(out.size() == 1);
  CHECK(out(0) == Approx(-0.125 - 0.69314718055994531 - 0.91893853320467274).epsilon(1e-14));

  // A standard normal at 0 has density 1 / sqrt(2 pi).
  MatrixD zero = MatrixD::Zero(1, 1);
  gaussian_log_prob(zero, zero, zero, out);
  CHECK(out(0) == Approx(-kHalfLog2Pi).epsilon(1e-15));

  // Several dimensions: the sum of the 1-D log-densities, per column.
  Rng rng(3);
  const Params p(rng, 4, 6);
  const MatrixD zz = uniform(rng, 4, 6, -2.0, 2.0);
  gaussian_log_prob(zz, p.mean, p.log_std, out);
  REQUIRE(out.size() == 6);
  for (Eigen::Index b = 0; b < 6; ++b) {
    double expected = 0.0;
    for (Eigen::Index i = 0; i < 4; ++i) {
      const double s = std::exp(p.log_std(i, b));
      const double r = (zz(i, b) - p.mean(i, b)) / s;
      expected += std::log(std::exp(-0.5 * r * r) / (s * std::sqrt(2 * kPi)));
    }
    CHECK(out(b) == Approx(expected).epsilon(1e-12));
  }
}

TEST_CASE("gaussian_log_prob gradients w.r.t. z, mean and log_std match finite differences") {
  Rng rng(4);
  Params p(rng, 3, 5);
  MatrixD z = p.mean + (p.log_std.array().exp() * normal(rng, 3, 5).array()).matrix();
  const VectorD c = uniform_vector(rng, 5, -1.0, 1.0);
  VectorD out;
  const auto loss = [&] {
    gaussian_log_prob(z, p.mean, p.log_std, out);
    return c.dot(out);
  };
  MatrixD gz, gm, gs;
  gaussian_log_prob_backward(z, p.mean, p.log_std, c, gz, gm, gs);
  check_gradient("z", gz, z, loss);
  check_gradient("mean", gm, p.mean, loss);
  check_gradient("log_std", gs, p.log_std, loss);
}

TEST_CASE("gaussian_entropy values and gradient") {
  // log_std = 0 in d dimensions: d * 0.5 * (1 + log 2 pi).
  VectorD out;
  gaussian_entropy(MatrixD(MatrixD::Zero(5, 3)), out);
  REQUIRE(out.size() == 3);
  for (Eigen::Index b = 0; b < 3; ++b)
    CHECK(out(b) == Approx(5 * 0.5 * (1 + std::log(2 * kPi))).epsilon(1e-14));
  // 1-D, std = 2: 0.5 (1 + log 2 pi) + log 2.
  MatrixD ls(1, 1);
  ls << std::log(2.0);
  gaussian_entropy(ls, out);
  CHECK(out(0) == Approx(0.5 * (1 + std::log(2 * kPi)) + std::log(2.0)).epsilon(1e-14));

  Rng rng(5);
  MatrixD log_std = uniform(rng, 4, 6, -1.0, 1.0);
  const VectorD c = uniform_vector(rng, 6, -1.0, 1.0);
  MatrixD grad;
  gaussian_entropy_backward(log_std, c, grad);
  check_gradient("log_std", grad, log_std, [&] {
    gaussian_entropy(log_std, out);
    return c.dot(out);
  });
}

TEST_CASE("kl_to_standard_normal values and gradients") {
  VectorD out;
  const MatrixD zero = MatrixD::Zero(3, 2);
  kl_to_standard_normal(zero, zero, out);
  REQUIRE(out.size() == 2);
  CHECK(out(0) == 0.0);
  CHECK(out(1) == 0.0);

  // KL(N(1, 2^2) || N(0, 1)) = 0.5 (4 + 1 - 1) - log 2, per dimension.
  MatrixD mean = MatrixD::Constant(2, 1, 1.0), log_std = MatrixD::Constant(2, 1, std::log(2.0));
  kl_to_standard_normal(mean, log_std, out);
  CHECK(out(0) == Approx(2 * (2.0 - std::log(2.0))).epsilon(1e-14));

  Rng rng(6);
  Params p(rng, 3, 7);
  kl_to_standard_normal(p.mean, p.log_std, out);
  CHECK((out.array() > 0).all());  // KL >= 0, and > 0 away from N(0, 1)
  const VectorD c = uniform_vector(rng, 7, -1.0, 1.0);
  const auto loss = [&] {
    kl_to_standard_normal(p.mean, p.log_std, out);
    return c.dot(out);
  };
  MatrixD gm, gs;
  kl_to_standard_normal_backward(p.mean, p.log_std, c, gm, gs);
  check_gradient("mean", gm, p.mean, loss);
  check_gradient("log_std", gs, p.log_std, loss);
}

TEST_CASE("kl_gaussians values and gradients w.r.t. all four inputs") {
  Rng rng(7);
  Params p(rng, 3, 6), q(rng, 3, 6);
  VectorD out, reference;

  // KL(p || p) = 0.
  kl_gaussians(p.mean, p.log_std, p.mean, p.log_std, out);
  CHECK(out.cwiseAbs().maxCoeff() < 1e-14);

  // KL(p || N(0, 1)) is kl_to_standard_normal(p).
  const MatrixD zero = MatrixD::Zero(3, 6);
  kl_gaussians(p.mean, p.log_std, zero, zero, out);
  kl_to_standard_normal(p.mean, p.log_std, reference);
  for (Eigen::Index b = 0; b < 6; ++b)
    CHECK(out(b) == Approx(reference(b)).epsilon(1e-13));

  // Closed form: KL(N(1, 1) || N(0, 2^2)) = log 2 + (1 + 1) / 8 - 0.5.
  MatrixD mp(1, 1), lp(1, 1), mq(1, 1), lq(1, 1);
  mp << 1.0;
  lp << 0.0;
  mq << 0.0;
  lq << std::log(2.0);
  kl_gaussians(mp, lp, mq, lq, out);
  CHECK(out(0) == Approx(std::log(2.0) + 0.25 - 0.5).epsilon(1e-14));

  kl_gaussians(p.mean, p.log_std, q.mean, q.log_std, out);
  CHECK((out.array() > 0).all());
  const VectorD c = uniform_vector(rng, 6, -1.0, 1.0);
  const auto loss = [&] {
    kl_gaussians(p.mean, p.log_std, q.mean, q.log_std, out);
    return c.dot(out);
  };
  MatrixD gmp, gsp, gmq, gsq;
  kl_gaussians_backward(p.mean, p.log_std, q.mean, q.log_std, c, gmp, gsp, gmq, gsq);
  check_gradient("mean_p", gmp, p.mean, loss);
  check_gradient("log_std_p", gsp, p.log_std, loss);
  check_gradient("mean_q", gmq, q.mean, loss);
  check_gradient("log_std_q", gsq, q.log_std, loss);
}

TEST_CASE("TanhGaussian log_prob matches a direct float64 computation for moderate u") {
  Rng rng(8);
  const Params p(rng, 3, 6);
  const MatrixD eps = normal(rng, 3, 6);
  TanhGaussian<double> dist;
  MatrixD action;
  VectorD log_prob;
  dist.forward(p.mean, p.log_std, eps, action, log_prob);
  REQUIRE(action.rows() == 3);
  REQUIRE(action.cols() == 6);
  REQUIRE(log_prob.size() == 6);
  for (Eigen::Index b = 0; b < 6; ++b) {
    double expected = 0.0;
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double s = std::exp(p.log_std(i, b));
      const double u = p.mean(i, b) + s * eps(i, b);
      REQUIRE(std::abs(u) < 5.0);  // moderate, where the naive formula is accurate
      const double r = (u - p.mean(i, b)) / s;
      const double log_normal = -0.5 * r * r - std::log(s) - 0.5 * std::log(2 * kPi);
      const double t = std::tanh(u);
      expected += log_normal - std::log(1.0 - t * t);
      CHECK(action(i, b) == Approx(t).epsilon(1e-14));
      CHECK(std::abs(action(i, b)) < 1.0);
    }
    CHECK(log_prob(b) == Approx(expected).epsilon(1e-10));
  }
}

TEST_CASE("TanhGaussian log_prob stays finite for large |u| where the naive formula fails") {
  // u = +-20 and +-40 (eps = 0, std = 1): 1 - tanh(u)^2 rounds to 0 in double.
  MatrixD mean(4, 1);
  mean << 20.0, -20.0, 40.0, -40.0;
  const MatrixD log_std = MatrixD::Zero(4, 1), eps = MatrixD::Zero(4, 1);
  double naive = 0.0;
  for (Eigen::Index i = 0; i < 4; ++i) {
    const double t = std::tanh(mean(i));
    naive += -kHalfLog2Pi - std::log(1.0 - t * t);
  }
  CHECK(!std::isfinite(naive));

  TanhGaussian<double> dist;
  MatrixD action;
  VectorD log_prob;
  dist.forward(mean, log_std, eps, action, log_prob);
  REQUIRE(std::isfinite(log_prob(0)));
  CHECK((action.array().abs() <= 1.0).all());
  // -log(1 - tanh(u)^2) = 2 (|u| - log 2 + log1p(exp(-2|u|))), log1p term negligible here.
  const double expected = 4 * -kHalfLog2Pi + 2 * (20 + 20 + 40 + 40 - 4 * std::log(2.0));
  CHECK(log_prob(0) == Approx(expected).epsilon(1e-14));

  // Gradients stay finite there too.
  MatrixD gm, gs;
  dist.backward(MatrixD::Ones(4, 1), VectorD::Ones(1), gm, gs);
  CHECK(gm.allFinite());
  CHECK(gs.allFinite());
  // d(-log(1 - tanh^2))/du = 2 tanh(u) -> +-2; the action path vanishes.
  CHECK(gm(0) == Approx(2.0));
  CHECK(gm(1) == Approx(-2.0));

  // And in float32.
  TanhGaussian<float> dist_f;
  MatrixF action_f;
  VectorF log_prob_f;
  MatrixF mean_f = to_float(mean);
  mean_f(2) = 100.0f;  // exp(-200) underflows in float
  dist_f.forward(mean_f, to_float(log_std), to_float(eps), action_f, log_prob_f);
  CHECK(std::isfinite(log_prob_f(0)));
  CHECK((action_f.array().abs() <= 1.0f).all());
  const double expected_f = 4 * -kHalfLog2Pi + 2 * (20 + 20 + 100 + 40 - 4 * std::log(2.0));
  CHECK(log_prob_f(0) == Approx(expected_f).epsilon(1e-5));
}

TEST_CASE("TanhGaussian gradients through the action and the log-probability") {
  Rng rng(9);
  Params p(rng, 4, 5);
  const MatrixD eps = normal(rng, 4, 5);
  const MatrixD g_action = uniform(rng, 4, 5, -1.0, 1.0);
  const VectorD c = uniform_vector(rng, 5, -1.0, 1.0);
  TanhGaussian<double> dist;
  MatrixD action;
  VectorD log_prob;

  // L = sum(G .* action) + sum(c .* log_prob), then each path on its own.
  struct Case {
    const char* name;
    double action_scale, log_prob_scale;
  };
  for (const Case& k : {Case{"both paths", 1.0, 1.0}, Case{"action only", 1.0, 0.0},
                        Case{"log_prob only", 0.0, 1.0}}) {
    CAPTURE(k.name);
    const MatrixD G = k.action_scale * g_action;
    const VectorD cc = k.log_prob_scale * c;
    const auto loss = [&] {
      dist.forward(p.mean, p.log_std, eps, action, log_prob);
      return (G.array() * action.array()).sum() + cc.dot(log_prob);
    };
    loss();
    MatrixD gm, gs;
    dist.backward(G, cc, gm, gs);
    check_gradient("mean", gm, p.mean, loss);
    check_gradient("log_std", gs, p.log_std, loss);
  }
}

TEST_CASE("float32 distributions agree with float64 on the same inputs") {
  Rng rng(10);
  const Params p(rng, 5, 8), q(rng, 5, 8);
  const MatrixD eps = normal(rng, 5, 8);
  const MatrixD z = uniform(rng, 5, 8, -2.0, 2.0);
  const VectorD c = uniform_vector(rng, 8, -1.0, 1.0);
  const MatrixF mean_f = to_float(p.mean), ls_f = to_float(p.log_std);
  const MatrixF mq_f = to_float(q.mean), lq_f = to_float(q.log_std);
  const MatrixF eps_f = to_float(eps), z_f = to_float(z);
  const VectorF c_f = to_float(c);
  VectorD out;
  VectorF out_f;
  MatrixD a, b, cm, dm;
  MatrixF a_f, b_f, c_f2, d_f;

  gaussian_rsample(p.mean, p.log_std, eps, a);
  gaussian_rsample(mean_f, ls_f, eps_f, a_f);
  CHECK(float_vs_double(a_f, a) < kFloatTol);

  gaussian_log_prob(z, p.mean, p.log_std, out);
  gaussian_log_prob(z_f, mean_f, ls_f, out_f);
  CHECK(float_vs_double(out_f, out) < kFloatTol);
  gaussian_log_prob_backward(z, p.mean, p.log_std, c, a, b, cm);
  gaussian_log_prob_backward(z_f, mean_f, ls_f, c_f, a_f, b_f, c_f2);
  CHECK(float_vs_double(a_f, a) < kFloatTol);
  CHECK(float_vs_double(b_f, b) < kFloatTol);
  CHECK(float_vs_double(c_f2, cm) < kFloatTol);

  gaussian_entropy(p.log_std, out);
  gaussian_entropy(ls_f, out_f);
  CHECK(float_vs_double(out_f, out) < kFloatTol);
  gaussian_entropy_backward(p.log_std, c, a);
  gaussian_entropy_backward(ls_f, c_f, a_f);
  CHECK(float_vs_double(a_f, a) < kFloatTol);

  kl_to_standard_normal(p.mean, p.log_std, out);
  kl_to_standard_normal(mean_f, ls_f, out_f);
  CHECK(float_vs_double(out_f, out) < kFloatTol);
  kl_to_standard_normal_backward(p.mean, p.log_std, c, a, b);
  kl_to_standard_normal_backward(mean_f, ls_f, c_f, a_f, b_f);
  CHECK(float_vs_double(a_f, a) < kFloatTol);
  CHECK(float_vs_double(b_f, b) < kFloatTol);

  kl_gaussians(p.mean, p.log_std, q.mean, q.log_std, out);
  kl_gaussians(mean_f, ls_f, mq_f, lq_f, out_f);
  CHECK(float_vs_double(out_f, out) < kFloatTol);
  kl_gaussians_backward(p.mean, p.log_std, q.mean, q.log_std, c, a, b, cm, dm);
  kl_gaussians_backward(mean_f, ls_f, mq_f, lq_f, c_f, a_f, b_f, c_f2, d_f);
  CHECK(float_vs_double(a_f, a) < kFloatTol);
  CHECK(float_vs_double(b_f, b) < kFloatTol);
  CHECK(float_vs_double(c_f2, cm) < kFloatTol);
  CHECK(float_vs_double(d_f, dm) < kFloatTol);

  TanhGaussian<double> dist;
  TanhGaussian<float> dist_f;
  MatrixD action;
  MatrixF action_f;
  dist.forward(p.mean, p.log_std, eps, action, out);
  dist_f.forward(mean_f, ls_f, eps_f, action_f, out_f);
  CHECK(float_vs_double(action_f, action) < kFloatTol);
  CHECK(float_vs_double(out_f, out) < kFloatTol);
  dist.backward(q.mean, c, a, b);
  dist_f.backward(mq_f, c_f, a_f, b_f);
  CHECK(float_vs_double(a_f, a) < kFloatTol);
  CHECK(float_vs_double(b_f, b) < kFloatTol);
}

TEST_CASE("distributions reuse outputs of the right shape (no reallocation)") {
  Rng rng(11);
  const Params p(rng, 4, 6), q(rng, 4, 6);
  const MatrixD eps = normal(rng, 4, 6);
  const VectorD c = uniform_vector(rng, 6, -1.0, 1.0);
  MatrixD m1(4, 6), m2(4, 6), m3(4, 6), m4(4, 6);
  VectorD out(6);
  const double* const p1 = m1.data();
  const double* const p2 = m2.data();
  const double* const p3 = m3.data();
  const double* const p4 = m4.data();
  const double* const po = out.data();
  const auto same = [&] {
    return m1.data() == p1 && m2.data() == p2 && m3.data() == p3 && m4.data() == p4 &&
           out.data() == po;
  };
  TanhGaussian<double> dist;
  for (int round = 0; round < 2; ++round) {
    CAPTURE(round);
    standard_normal(rng, 4, 6, m1);
    CHECK(same());
    gaussian_rsample(p.mean, p.log_std, eps, m1);
    CHECK(same());
    gaussian_log_prob(m1, p.mean, p.log_std, out);
    CHECK(same());
    gaussian_log_prob_backward(m1, p.mean, p.log_std, c, m2, m3, m4);
    CHECK(same());
    gaussian_entropy(p.log_std, out);
    CHECK(same());
    gaussian_entropy_backward(p.log_std, c, m2);
    CHECK(same());
    kl_to_standard_normal(p.mean, p.log_std, out);
    CHECK(same());
    kl_to_standard_normal_backward(p.mean, p.log_std, c, m2, m3);
    CHECK(same());
    kl_gaussians(p.mean, p.log_std, q.mean, q.log_std, out);
    CHECK(same());
    kl_gaussians_backward(p.mean, p.log_std, q.mean, q.log_std, c, m1, m2, m3, m4);
    CHECK(same());
    dist.forward(p.mean, p.log_std, eps, m1, out);
    CHECK(same());
    dist.backward(q.mean, c, m2, m3);
    CHECK(same());
  }
  // Outputs of another shape are resized.
  MatrixD wrong(1, 1);
  VectorD wrong_out(2);
  gaussian_log_prob_backward(p.mean, p.mean, p.log_std, c, wrong, m2, m3);
  CHECK(wrong.rows() == 4);
  CHECK(wrong.cols() == 6);
  gaussian_entropy(p.log_std, wrong_out);
  CHECK(wrong_out.size() == 6);
}

TEST_CASE("distributions reject inputs of mismatched shapes") {
  const MatrixD a = MatrixD::Zero(3, 4), b = MatrixD::Zero(3, 5);
  const VectorD g4 = VectorD::Zero(4), g5 = VectorD::Zero(5);
  MatrixD m1, m2, m3, m4;
  VectorD out;
  CHECK_THROWS_AS(gaussian_rsample(a, b, a, m1), bcpo::Error);
  CHECK_THROWS_AS(gaussian_log_prob(a, a, b, out), bcpo::Error);
  CHECK_THROWS_AS(gaussian_log_prob_backward(a, a, a, g5, m1, m2, m3), bcpo::Error);
  CHECK_THROWS_AS(gaussian_entropy_backward(a, g5, m1), bcpo::Error);
  CHECK_THROWS_AS(kl_to_standard_normal(a, b, out), bcpo::Error);
  CHECK_THROWS_AS(kl_gaussians(a, a, b, a, out), bcpo::Error);
  CHECK_THROWS_AS(kl_gaussians_backward(a, a, a, a, g5, m1, m2, m3, m4), bcpo::Error);
  TanhGaussian<double> dist;
  CHECK_THROWS_AS(dist.backward(a, g4, m1, m2), bcpo::Error);  // before any forward
  dist.forward(a, a, a, m1, out);
  CHECK_THROWS_AS(dist.backward(b, g5, m1, m2), bcpo::Error);
  CHECK_THROWS_AS(dist.backward(a, g5, m1, m2), bcpo::Error);
  CHECK_NOTHROW(dist.backward(a, g4, m1, m2));
}
