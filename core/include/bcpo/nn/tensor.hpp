#pragma once
// Tensor types of the neural-network core. Layout: one column per sample (Eigen's column-major
// default), so a batch of B vectors of size n is an n x B matrix and each sample is contiguous.
// Everything is templated on the scalar: float for training, double for the reference checks.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bcpo/export.hpp"

namespace bcpo::nn {

template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
template <typename T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using RowVector = Eigen::Matrix<T, 1, Eigen::Dynamic>;
// A read-only view of a matrix or of a block of its leading columns.
template <typename T>
using ConstMatrixView = Eigen::Ref<const Matrix<T>>;

// A trainable tensor and the gradient accumulated into it by backward passes.
template <typename T>
struct Parameter {
  std::string name;  // unique within its module, e.g. "layer0.weight"
  Matrix<T> value;
  Matrix<T> grad;  // same shape as value; zeroed by zero_grad()
  Eigen::Index size() const { return value.size(); }
};

template <typename T>
using ParameterList = std::vector<Parameter<T>*>;
// Read-only access, e.g. from a const save().
template <typename T>
using ConstParameterList = std::vector<const Parameter<T>*>;

// dst's rows [first_row, first_row + src.rows()) = src (the same number of columns), for the
// few-row blocks agents stack into network inputs ([s; z], [s; a]): a masked vector copy per
// column where the build has AVX-512. Throws bcpo::Error when the block does not fit.
BCPO_API void copy_rows_into(const Eigen::Ref<const Matrix<float>>& src, Matrix<float>& dst,
                             Eigen::Index first_row);

template <typename T>
void zero_grad(const ParameterList<T>& params) {
  for (auto* p : params)
    p->grad.setZero();
}

// Reads one float per 64-byte line of every parameter value, in order: brings values the other
// thread of a WorkerPool has just written into this core's cache as one sequential stream. The
// kernel's first pass over a weight matrix is strided (32 rows of each column), and fetching
// those lines from the other core one by one cost the actor's next forward pass about 50 us
// on the AMD VM (docs/performance.md); the stream costs a few. Changes nothing.
template <typename T>
void prefetch_values(const ParameterList<T>& params) {
  constexpr Eigen::Index kPerLine = 64 / static_cast<Eigen::Index>(sizeof(T));
  T sum = 0;
  for (const auto* p : params) {
    const T* data = p->value.data();
    for (Eigen::Index i = 0; i < p->value.size(); i += kPerLine)
      sum += data[i];
  }
  // Keeps the loads: the sum goes nowhere else.
  asm volatile("" : : "r"(&sum) : "memory");
}

}  // namespace bcpo::nn
