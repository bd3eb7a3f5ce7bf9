#include "bcpo/nn/tensor.hpp"

#include <string>

#include "bcpo/error.hpp"

#include "simd.hpp"

namespace bcpo::nn {

void copy_rows_into(const Eigen::Ref<const Matrix<float>>& src, Matrix<float>& dst,
                    Eigen::Index first_row) {
  const Eigen::Index rows = src.rows(), cols = src.cols();
  if (first_row < 0 || first_row + rows > dst.rows() || cols != dst.cols()) {
    throw Error("copy_rows_into: a " + std::to_string(rows) + "x" + std::to_string(cols) +
                " block does not fit rows " + std::to_string(first_row) + ".. of a " +
                std::to_string(dst.rows()) + "x" + std::to_string(dst.cols()) + " matrix");
  }
  if (rows == 0 || cols == 0)
    return;  // an empty block may have no storage to point into
  const float* from = src.data();
  float* to = dst.data() + first_row;
#if defined(__AVX512F__)
  if (rows <= 16) {
    // One masked load and store per column: Eigen's block copy runs a scalar loop of `rows`.
    const __mmask16 lanes = simd::first_lanes(rows);
    for (Eigen::Index j = 0; j < cols; ++j) {
      _mm512_mask_storeu_ps(to + j * dst.rows(), lanes,
                            _mm512_maskz_loadu_ps(lanes, from + j * src.outerStride()));
    }
    return;
  }
#endif
  dst.middleRows(first_row, rows) = src;
}

}  // namespace bcpo::nn
