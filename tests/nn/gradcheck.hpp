#pragma once
// Finite-difference gradient checks in float64 for the neural-network tests.
#include <cmath>
#include <functional>

#include "bcpo/nn/tensor.hpp"

namespace bcpo::test {

using MatrixD = bcpo::nn::Matrix<double>;

// Central differences of the scalar `loss()` with respect to every entry of `x` (perturbed in
// place and restored). Returns the numeric gradient.
inline MatrixD numeric_gradient(MatrixD& x, const std::function<double()>& loss, double h = 1e-6) {
  MatrixD g(x.rows(), x.cols());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double saved = x.data()[i];
    x.data()[i] = saved + h;
    const double up = loss();
    x.data()[i] = saved - h;
    const double down = loss();
    x.data()[i] = saved;
    g.data()[i] = (up - down) / (2 * h);
  }
  return g;
}

// ||a - b|| / (||a|| + ||b||), the usual relative error of a gradient check; 0 when both vanish.
inline double relative_error(const MatrixD& analytic, const MatrixD& numeric) {
  const double denom = analytic.norm() + numeric.norm();
  if (denom == 0.0)
    return 0.0;
  return (analytic - numeric).norm() / denom;
}

}  // namespace bcpo::test
