#include "bcpo/nn/gemm.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/parallel.hpp"

#if defined(__AVX512F__)
#include <immintrin.h>
// GCC 12 warns inside its own AVX-512 shuffle intrinsics (their "undefined" pass-through
// operand; GCC bug 105593, fixed in 13). Nothing in this file reads an uninitialised value.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#endif

namespace bcpo::nn::fast_gemm {

using Index = Eigen::Index;

namespace {
void check_shape(const FloatView& out, Index rows, Index cols, const char* product) {
  if (out.rows() != rows || out.cols() != cols) {
    throw Error(std::string("fast_gemm: the output of ") + product + " is " +
                std::to_string(out.rows()) + "x" + std::to_string(out.cols()) +
                ", the product is " + std::to_string(rows) + "x" + std::to_string(cols));
  }
}
}  // namespace

#if defined(__AVX512F__)
namespace {

// One register tile: 32 output rows (two 16-float vectors) by 12 output columns, 24 accumulators
// of the 32 vector registers, so each loaded left vector feeds 12 FMAs and each broadcast 2.
constexpr Index kTileRows = 32;
constexpr Index kTileCols = 12;
// Below these the tile's wasted lanes cost more than Eigen's product (measured). A short depth
// costs the tile nothing: at 64 x 3 x 100 (a Pendulum actor's first layer) it ran at 1.7x
// Eigen, and at a depth of 1 or 2 (a critic's scalar head, backwards) 2x (docs/performance.md).
constexpr Index kMinRows = 8;
constexpr Index kMinCols = 8;
constexpr Index kMinDepth = 1;

// A strided operand: element (i, k) at data[i * row_stride + k * col_stride].
struct Operand {
  const float* data;
  Index row_stride;
  Index col_stride;
};

__mmask16 first_lanes(Index count) {
  if (count >= 16)
    return 0xFFFF;
  return count <= 0 ? 0 : static_cast<__mmask16>((1u << count) - 1);
}

// out(0:rows, 0:cols) (+)= lhs_tile * rhs_tile over `depth`. lhs: 32 contiguous rows per depth
// step, `lhs_step` floats apart; masked loads, so a partial tile never reads past the rows.
// rhs: element (k, j) at rhs[k + j * rhs_stride] when kRhsColumnsContiguous, else at
// rhs[k * rhs_stride + j]. Broadcasting from the operand in place needs no packing of it.
template <bool kRhsColumnsContiguous>
void multiply_tile(Index depth, const float* lhs, Index lhs_step, const float* rhs,
                   Index rhs_stride, float* out, Index out_stride, Index rows, Index cols,
                   bool accumulate) {
  const __mmask16 low_rows = first_lanes(rows);
  const __mmask16 high_rows = first_lanes(rows - 16);
  __m512 low[kTileCols];
  __m512 high[kTileCols];
#pragma GCC unroll 12
  for (Index j = 0; j < kTileCols; ++j) {
    low[j] = _mm512_setzero_ps();
    high[j] = _mm512_setzero_ps();
  }
  // Columns past `cols` would read past the operand: point them at column 0 (results dropped).
  const float* rhs_column[kTileCols];
  for (Index j = 0; j < kTileCols; ++j) {
    const Index column = j < cols ? j : 0;
    rhs_column[j] = kRhsColumnsContiguous ? rhs + column * rhs_stride : rhs + column;
  }
  for (Index k = 0; k < depth; ++k) {
    const float* lhs_k = lhs + k * lhs_step;
    const __m512 a_low = _mm512_maskz_loadu_ps(low_rows, lhs_k);
    const __m512 a_high = _mm512_maskz_loadu_ps(high_rows, lhs_k + 16);
    const Index rhs_offset = kRhsColumnsContiguous ? k : k * rhs_stride;
#pragma GCC unroll 12
    for (Index j = 0; j < kTileCols; ++j) {
      const __m512 b = _mm512_set1_ps(rhs_column[j][rhs_offset]);
      low[j] = _mm512_fmadd_ps(a_low, b, low[j]);
      high[j] = _mm512_fmadd_ps(a_high, b, high[j]);
    }
  }
  // A constant trip count, so the accumulators stay registers (a variable one spills them).
#pragma GCC unroll 12
  for (Index j = 0; j < kTileCols; ++j) {
    if (j >= cols)
      break;
    float* out_j = out + j * out_stride;
    if (accumulate) {
      low[j] = _mm512_add_ps(low[j], _mm512_maskz_loadu_ps(low_rows, out_j));
      high[j] = _mm512_add_ps(high[j], _mm512_maskz_loadu_ps(high_rows, out_j + 16));
    }
    _mm512_mask_storeu_ps(out_j, low_rows, low[j]);
    _mm512_mask_storeu_ps(out_j + 16, high_rows, high[j]);
  }
}

// 16 x 16 block transpose: dst row c (dst + c * dst_stride) = src column c, where src row r is
// src + r * src_stride. The unpack/shuffle network below leaves 128-bit lanes 1 and 2 swapped
// on both axes; loading and storing through that (self-inverse) permutation undoes it.
void transpose_16x16(const float* src, Index src_stride, float* dst, Index dst_stride) {
  static constexpr int kLaneSwap[16] = {0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15};
  __m512 r[16];
  __m512 t[16];
  for (int i = 0; i < 16; ++i)
    r[i] = _mm512_loadu_ps(src + kLaneSwap[i] * src_stride);
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    r[i] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    r[i + 1] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    r[i + 2] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    r[i + 3] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int i = 0; i < 8; ++i) {
    t[i] = _mm512_shuffle_f32x4(r[i], r[i + 8], 0x88);
    t[i + 8] = _mm512_shuffle_f32x4(r[i], r[i + 8], 0xdd);
  }
  for (int i = 0; i < 4; ++i) {
    r[i] = _mm512_shuffle_f32x4(t[i], t[i + 4], 0x88);
    r[i + 4] = _mm512_shuffle_f32x4(t[i], t[i + 4], 0xdd);
    r[i + 8] = _mm512_shuffle_f32x4(t[i + 8], t[i + 12], 0x88);
    r[i + 12] = _mm512_shuffle_f32x4(t[i + 8], t[i + 12], 0xdd);
  }
  for (int i = 0; i < 16; ++i)
    _mm512_storeu_ps(dst + kLaneSwap[i] * dst_stride, r[i]);
}

// Copies lhs rows [first, first + 32) into a tile-major block: depth step k holds the 32 rows
// contiguously (zeros past `rows`). Used when the rows are not contiguous in memory (w^T).
void pack_lhs_tile(const Operand& lhs, Index first, Index rows, Index depth, float* packed) {
  for (Index half = 0; half < 2; ++half) {
    const Index r0 = first + 16 * half;
    const Index valid = std::clamp<Index>(rows - 16 * half, 0, 16);
    float* dst = packed + 16 * half;
    Index k = 0;
    if (valid == 16 && lhs.col_stride == 1) {
      for (; k + 16 <= depth; k += 16)
        transpose_16x16(lhs.data + r0 * lhs.row_stride + k, lhs.row_stride, dst + k * kTileRows,
                        kTileRows);
    }
    for (; k < depth; ++k) {
      for (Index r = 0; r < 16; ++r) {
        dst[k * kTileRows + r] =
            r < valid ? lhs.data[(r0 + r) * lhs.row_stride + k * lhs.col_stride] : 0.0f;
      }
    }
  }
}

// out (rows x cols, column-major, out_stride) (+)= lhs (rows x depth) * rhs (depth x cols).
// rhs must have a unit stride on one axis (every product of the layers does).
void gemm(Index rows, Index cols, Index depth, const Operand& lhs, const Operand& rhs, float* out,
          Index out_stride, bool accumulate) {
  const Index row_tiles = (rows + kTileRows - 1) / kTileRows;
  const float* lhs_base = lhs.data;
  Index lhs_step = lhs.col_stride;
  Index lhs_tile_stride = kTileRows;  // floats from one row tile to the next
  if (lhs.row_stride != 1) {
    // Grows once (per thread, or per piece of a WorkerPool run) to the largest operand, then
    // the hot path allocates nothing.
    std::vector<float>& packed = piece_scratch();
    const auto needed = static_cast<std::size_t>(row_tiles * kTileRows * depth);
    if (packed.size() < needed)
      packed.resize(needed);
    for (Index tile = 0; tile < row_tiles; ++tile) {
      pack_lhs_tile(lhs, tile * kTileRows, rows - tile * kTileRows, depth,
                    packed.data() + tile * kTileRows * depth);
    }
    lhs_base = packed.data();
    lhs_step = kTileRows;
    lhs_tile_stride = kTileRows * depth;
  }
  const bool rhs_columns_contiguous = rhs.row_stride == 1;
  const Index rhs_stride = rhs_columns_contiguous ? rhs.col_stride : rhs.row_stride;
  // Column tiles outside: a 12-column slice of rhs stays in L1 while every row tile passes.
  for (Index col = 0; col < cols; col += kTileCols) {
    const float* rhs_tile = rhs.data + col * (rhs_columns_contiguous ? rhs.col_stride : 1);
    for (Index tile = 0; tile < row_tiles; ++tile) {
      const float* lhs_tile = lhs_base + tile * lhs_tile_stride;
      float* out_tile = out + col * out_stride + tile * kTileRows;
      const Index tile_rows = rows - tile * kTileRows;
      if (rhs_columns_contiguous) {
        multiply_tile<true>(depth, lhs_tile, lhs_step, rhs_tile, rhs_stride, out_tile, out_stride,
                            tile_rows, cols - col, accumulate);
      } else {
        multiply_tile<false>(depth, lhs_tile, lhs_step, rhs_tile, rhs_stride, out_tile, out_stride,
                             tile_rows, cols - col, accumulate);
      }
    }
  }
}

bool worth_the_kernel(Index rows, Index cols, Index depth) {
  return rows >= kMinRows && cols >= kMinCols && depth >= kMinDepth;
}

}  // namespace

bool available() {
  return true;
}

bool uses_kernel(Index rows, Index cols, Index depth) {
  return worth_the_kernel(rows, cols, depth);
}

void multiply(const ConstFloatView& w, const ConstFloatView& x, FloatView y) {
  check_shape(y, w.rows(), x.cols(), "w x");
  if (!worth_the_kernel(w.rows(), x.cols(), w.cols())) {
    y.noalias() = w * x;
    return;
  }
  gemm(w.rows(), x.cols(), w.cols(), {w.data(), 1, w.outerStride()}, {x.data(), 1, x.outerStride()},
       y.data(), y.outerStride(), false);
}

void add_multiply_transposed_rhs(const ConstFloatView& g, const ConstFloatView& x, FloatView sum) {
  check_shape(sum, g.rows(), x.rows(), "g x^T");
  if (!worth_the_kernel(g.rows(), x.rows(), g.cols())) {
    sum.noalias() += g * x.transpose();
    return;
  }
  // x^T(k, j) = x(j, k)
  gemm(g.rows(), x.rows(), g.cols(), {g.data(), 1, g.outerStride()}, {x.data(), x.outerStride(), 1},
       sum.data(), sum.outerStride(), true);
}

void multiply_transposed_lhs(const ConstFloatView& w, const ConstFloatView& g, FloatView y) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  if (!worth_the_kernel(w.cols(), g.cols(), w.rows())) {
    y.noalias() = w.transpose() * g;
    return;
  }
  // w^T(i, k) = w(k, i)
  gemm(w.cols(), g.cols(), w.rows(), {w.data(), w.outerStride(), 1}, {g.data(), 1, g.outerStride()},
       y.data(), y.outerStride(), false);
}

#else  // no AVX-512: Eigen throughout

bool available() {
  return false;
}

bool uses_kernel(Index, Index, Index) {
  return false;
}

void multiply(const ConstFloatView& w, const ConstFloatView& x, FloatView y) {
  check_shape(y, w.rows(), x.cols(), "w x");
  y.noalias() = w * x;
}

void add_multiply_transposed_rhs(const ConstFloatView& g, const ConstFloatView& x, FloatView sum) {
  check_shape(sum, g.rows(), x.rows(), "g x^T");
  sum.noalias() += g * x.transpose();
}

void multiply_transposed_lhs(const ConstFloatView& w, const ConstFloatView& g, FloatView y) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  y.noalias() = w.transpose() * g;
}

#endif

}  // namespace bcpo::nn::fast_gemm
