#include "bcpo/nn/gemm.hpp"

#include "gemm_internal.hpp"

#include <algorithm>
#include <array>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/parallel.hpp"
#include "simd.hpp"

#if defined(__AVX512F__)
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

void check_bias(const ConstFloatView& bias, Index rows) {
  if (bias.rows() != rows || bias.cols() != 1) {
    throw Error("fast_gemm: the bias of w x + b is " + std::to_string(bias.rows()) + "x" +
                std::to_string(bias.cols()) + ", the product has " + std::to_string(rows) +
                " rows");
  }
}

// positive_of has y's rows, and y's columns (none named) or the columns named.
void check_positive_of(const ConstFloatView& positive_of, const FloatView& y,
                       std::span<const Eigen::Index> columns) {
  if (columns.empty()) {
    if (positive_of.rows() != y.rows() || positive_of.cols() != y.cols()) {
      throw Error("fast_gemm: the ReLU output selecting w^T g is " +
                  std::to_string(positive_of.rows()) + "x" + std::to_string(positive_of.cols()) +
                  ", the product is " + std::to_string(y.rows()) + "x" + std::to_string(y.cols()));
    }
    return;
  }
  if (positive_of.rows() != y.rows() || static_cast<Eigen::Index>(columns.size()) != y.cols()) {
    throw Error("fast_gemm: the ReLU output selecting w^T g has " +
                std::to_string(positive_of.rows()) + " rows and " + std::to_string(columns.size()) +
                " columns named, the product is " + std::to_string(y.rows()) + "x" +
                std::to_string(y.cols()));
  }
  for (const Eigen::Index c : columns) {
    if (c < 0 || c >= positive_of.cols()) {
      throw Error("fast_gemm: column " + std::to_string(c) + " of a " +
                  std::to_string(positive_of.cols()) + "-column ReLU output");
    }
  }
}

// y = positive_of > 0 ? y : +0, in place, for the products whose path has no such store; column
// j of y by column columns[j] of positive_of where columns are given.
void keep_where_positive(const ConstFloatView& positive_of, FloatView y,
                         std::span<const Eigen::Index> columns = {}) {
  for (Eigen::Index j = 0; j < y.cols(); ++j) {
    const float* positive =
        positive_of.col(columns.empty() ? j : columns[static_cast<std::size_t>(j)]).data();
    float* out = y.col(j).data();
#if defined(__AVX512F__)
    for (Eigen::Index i = 0; i < y.rows(); i += 16) {
      const __mmask16 lanes = simd::first_lanes(y.rows() - i);
      const __mmask16 on = _mm512_mask_cmp_ps_mask(
          lanes, _mm512_maskz_loadu_ps(lanes, positive + i), _mm512_setzero_ps(), _CMP_GT_OQ);
      _mm512_mask_storeu_ps(out + i, lanes, _mm512_maskz_loadu_ps(on, out + i));
    }
#else
    for (Eigen::Index i = 0; i < y.rows(); ++i)
      out[i] = positive[i] > 0.0f ? out[i] : 0.0f;
#endif
  }
}

// The product, then the bias and ReLU as Linear applies them after Eigen's product.
void eigen_multiply_add_bias(const ConstFloatView& w, const ConstFloatView& x,
                             const ConstFloatView& bias, bool relu, FloatView y) {
  y.noalias() = w * x;
  y.colwise() += bias.col(0);
  if (relu)
    y = y.array().max(0.0f).matrix();
}
}  // namespace

#if defined(__AVX512F__)
namespace {

// One register tile: 32 output rows (two 16-float vectors) by up to 12 output columns, 24
// accumulators of the 32 vector registers, so each loaded left vector feeds 12 FMAs and each
// broadcast 2. A product's last column tile (and a product of fewer than 12 columns) uses a
// narrower tile of exactly the columns left, so no FMA is spent on a dropped column.
constexpr Index kTileRows = 32;
constexpr Index kTileCols = 12;
// A product with fewer output rows than this takes another path (gemm below) so that its many
// columns fill the vector lanes; with both sides below it, Eigen's product is faster.
constexpr Index kMinRows = 8;

// What the kernel does with each finished element (i, j): out = acc, or acc + out (accumulate),
// or acc + bias[i], then max(0, .) when relu (a dense layer's forward pass, fused so that the
// output is written once: the same float operations, in the same order, as Eigen's
// y.colwise() += bias and y.max(0) after the product, so the same bits), or acc where
// positive_of(i, j) > 0 and +0 elsewhere (an input gradient through the ReLU of the layer below,
// whose output positive_of is: the same select as that layer's own pass over it, so the same
// bits). Kernels take it by reference and copy it at entry: the copy stays in registers, where
// fields read through the reference were reloaded after each of the epilogue's intrinsic stores
// (they may alias any object), and a struct over 16 bytes passed by value goes through the
// stack, whose read-back stalled each tile's call on a store-forwarding miss.
struct Store {
  const float* bias = nullptr;
  const float* positive_of = nullptr;  // column-major, positive_stride apart
  Index positive_stride = 0;
  // Output column j selects by column positive_columns[j] of positive_of (by column j without).
  const Index* positive_columns = nullptr;
  bool accumulate = false;
  bool relu = false;
};

// Eigen's max(x, 0) keeps x when it is NaN or a zero of either sign: so does this.
float relu_like_eigen(float x) {
  return x < 0.0f ? 0.0f : x;
}
float finish(const Store& store, float value, float old, Index row) {
  if (store.accumulate)
    return value + old;
  if (store.bias == nullptr)
    return value;
  value = value + store.bias[row];
  return store.relu ? relu_like_eigen(value) : value;
}

// The column of positive_of that output column j selects by.
inline Index positive_column(const Store& store, Index j) {
  return store.positive_columns != nullptr ? store.positive_columns[j] : j;
}

// The same for a vector of finished elements: `old` is where they are stored, `bias` the
// vector of their rows' biases, `positive` where positive_of holds them.
[[gnu::always_inline]] inline __m512 finish_vector(const Store& store, __m512 value,
                                                   __mmask16 lanes, const float* old, __m512 bias,
                                                   const float* positive) {
  if (store.accumulate)
    return _mm512_add_ps(value, _mm512_maskz_loadu_ps(lanes, old));
  if (store.bias != nullptr) {
    value = _mm512_add_ps(value, bias);
    // Eigen's operand order: x if NaN or a zero
    return store.relu ? _mm512_max_ps(_mm512_setzero_ps(), value) : value;
  }
  if (store.positive_of != nullptr) {
    const __mmask16 on = _mm512_mask_cmp_ps_mask(lanes, _mm512_maskz_loadu_ps(lanes, positive),
                                                 _mm512_setzero_ps(), _CMP_GT_OQ);
    return _mm512_maskz_mov_ps(on, value);
  }
  return value;
}

// A strided operand: element (i, k) at data[i * row_stride + k * col_stride].
struct Operand {
  const float* data;
  Index row_stride;
  Index col_stride;
};

using simd::first_lanes;

// out(0:rows, 0:kCols) (+)= lhs_tile * rhs_tile over `depth`, for 16 * kVectors rows. lhs: the
// rows of each 32-row half contiguous per depth step, `lhs_step` floats apart, the first half at
// lhs_low, the second (kVectors 4) at lhs_high; masked loads, so a partial tile never reads past
// the rows. rhs: element (k, j) at rhs[k + j * rhs_stride] when kRhsColumnsContiguous, else at
// rhs[k * rhs_stride + j]. Broadcasting from the operand in place needs no packing of it.
// Every output element is one FMA chain over k = 0, 1, ... from zero (then `store`'s step),
// whichever tile, path or block of the product computes it. store.bias starts at the tile's row.
template <Index kCols, Index kVectors, bool kRhsColumnsContiguous>
void multiply_tile(Index depth, const float* lhs_low, const float* lhs_high, Index lhs_step,
                   const float* rhs, Index rhs_stride, float* out, Index out_stride, Index rows,
                   const Store& store_ref) {
  const Store store = store_ref;
  __mmask16 lanes[kVectors];
  for (Index v = 0; v < kVectors; ++v)
    lanes[v] = first_lanes(rows - 16 * v);
  __m512 acc[kVectors][kCols];
#pragma GCC unroll 12
  for (Index j = 0; j < kCols; ++j) {
#pragma GCC unroll 4
    for (Index v = 0; v < kVectors; ++v)
      acc[v][j] = _mm512_setzero_ps();
  }
  for (Index k = 0; k < depth; ++k) {
    __m512 a[kVectors];
    a[0] = _mm512_maskz_loadu_ps(lanes[0], lhs_low + k * lhs_step);
    a[1] = _mm512_maskz_loadu_ps(lanes[1], lhs_low + k * lhs_step + 16);
    if constexpr (kVectors == 4) {
      a[2] = _mm512_maskz_loadu_ps(lanes[2], lhs_high + k * lhs_step);
      a[3] = _mm512_maskz_loadu_ps(lanes[3], lhs_high + k * lhs_step + 16);
    }
    const float* rhs_k = kRhsColumnsContiguous ? rhs + k : rhs + k * rhs_stride;
#pragma GCC unroll 12
    for (Index j = 0; j < kCols; ++j) {
      const __m512 b = _mm512_set1_ps(rhs_k[kRhsColumnsContiguous ? j * rhs_stride : j]);
#pragma GCC unroll 4
      for (Index v = 0; v < kVectors; ++v)
        acc[v][j] = _mm512_fmadd_ps(a[v], b, acc[v][j]);
    }
  }
  __m512 bias[kVectors] = {};
  if (store.bias != nullptr) {
    for (Index v = 0; v < kVectors; ++v)
      bias[v] = _mm512_maskz_loadu_ps(lanes[v], store.bias + 16 * v);
  }
  // Constant trip counts, so the accumulators stay registers (a variable one spills them).
#pragma GCC unroll 12
  for (Index j = 0; j < kCols; ++j) {
    float* out_j = out + j * out_stride;
    const float* positive_j = store.positive_of + positive_column(store, j) * store.positive_stride;
#pragma GCC unroll 4
    for (Index v = 0; v < kVectors; ++v) {
      acc[v][j] =
          finish_vector(store, acc[v][j], lanes[v], out_j + 16 * v, bias[v], positive_j + 16 * v);
      _mm512_mask_storeu_ps(out_j + 16 * v, lanes[v], acc[v][j]);
    }
  }
}

// Tiles up to this many columns wide cover 64 rows (4 vectors): with 2 vectors, so few FMA
// chains would wait on the FMA latency; wider tiles cover 32 rows (24 accumulators at 12).
constexpr Index kTallTileMaxCols = 6;

using Tile = void (*)(Index, const float*, const float*, Index, const float*, Index, float*, Index,
                      Index, const Store&);

// The tile for each width 1 to kTileCols.
template <bool kRhsColumnsContiguous, std::size_t... kWidth>
constexpr std::array<Tile, sizeof...(kWidth)> tiles_by_width(std::index_sequence<kWidth...>) {
  return {&multiply_tile < static_cast<Index>(kWidth) + 1,
          static_cast<Index>(kWidth) + 1 <= kTallTileMaxCols ? 4 : 2, kRhsColumnsContiguous > ...};
}
template <bool kRhsColumnsContiguous>
constexpr auto kTiles =
    tiles_by_width<kRhsColumnsContiguous>(std::make_index_sequence<kTileCols>{});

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

// Floats the packed copy of lhs takes: rows whose elements are not contiguous (w^T) are packed.
Index packed_lhs_floats(Index rows, Index depth, const Operand& lhs) {
  const Index row_tiles = (rows + kTileRows - 1) / kTileRows;
  return lhs.row_stride == 1 ? 0 : row_tiles * kTileRows * depth;
}

// out (rows x cols, column-major, out_stride) (+)= lhs (rows x depth) * rhs (depth x cols), on
// the tiles. rhs must have a unit stride on one axis (every product of the layers does). `pack`
// holds packed_lhs_floats(rows, depth, lhs) floats.
void tiled_gemm(Index rows, Index cols, Index depth, const Operand& lhs, const Operand& rhs,
                float* out, Index out_stride, const Store& store, float* pack) {
  const Index row_tiles = (rows + kTileRows - 1) / kTileRows;
  const float* lhs_base = lhs.data;
  Index lhs_step = lhs.col_stride;
  Index lhs_tile_stride = kTileRows;  // floats from one row tile to the next
  if (lhs.row_stride != 1) {
    for (Index tile = 0; tile < row_tiles; ++tile) {
      pack_lhs_tile(lhs, tile * kTileRows, rows - tile * kTileRows, depth,
                    pack + tile * kTileRows * depth);
    }
    lhs_base = pack;
    lhs_step = kTileRows;
    lhs_tile_stride = kTileRows * depth;
  }
  const bool rhs_columns_contiguous = rhs.row_stride == 1;
  const Index rhs_stride = rhs_columns_contiguous ? rhs.col_stride : rhs.row_stride;
  // Column tiles outside: a 12-column slice of rhs stays in L1 while every row tile passes.
  for (Index col = 0; col < cols; col += kTileCols) {
    const Index tile_cols = std::min(kTileCols, cols - col);
    const Tile multiply_tile_here = rhs_columns_contiguous
                                        ? kTiles<true>[static_cast<std::size_t>(tile_cols - 1)]
                                        : kTiles<false>[static_cast<std::size_t>(tile_cols - 1)];
    const Index tiles_per_step = tile_cols <= kTallTileMaxCols ? 2 : 1;
    const float* rhs_tile = rhs.data + col * (rhs_columns_contiguous ? rhs.col_stride : 1);
    for (Index tile = 0; tile < row_tiles; tile += tiles_per_step) {
      const float* lhs_low = lhs_base + tile * lhs_tile_stride;
      // A tall tile's second half; its lanes are all masked off past the last row tile.
      const float* lhs_high = tile + 1 < row_tiles ? lhs_low + lhs_tile_stride : lhs_low;
      Store tile_store = store;
      if (store.bias != nullptr)
        tile_store.bias = store.bias + tile * kTileRows;
      if (store.positive_of != nullptr && store.positive_columns != nullptr) {
        tile_store.positive_of = store.positive_of + tile * kTileRows;
        tile_store.positive_columns = store.positive_columns + col;
      } else if (store.positive_of != nullptr) {
        tile_store.positive_of = store.positive_of + col * store.positive_stride + tile * kTileRows;
      }
      multiply_tile_here(depth, lhs_low, lhs_high, lhs_step, rhs_tile, rhs_stride,
                         out + col * out_stride + tile * kTileRows, out_stride,
                         rows - tile * kTileRows, tile_store);
    }
  }
}

// Products over at most this many depth steps (a first layer over 3-4 inputs, a head's input
// gradient over its 1-2 outputs) spend most of a tile's time outside its few FMAs: they take
// narrow_depth_gemm.
constexpr Index kNarrowDepth = 4;

// out (+)= lhs rhs for depth <= kNarrowDepth, 64 rows at a time: those rows of every depth step
// of lhs stay in 16 registers while each column of the output is computed from broadcasts of
// its rhs column. Each element is the tiles' FMA chain over k = 0, 1, ... from zero, then the
// store's step: the same bits as on the tiles.
// kDepth is a constant so that lhs's values stay registers (an array indexed at run time
// lives in memory).
template <Index kDepth>
void narrow_depth_gemm(Index rows, Index cols, const Operand& lhs, const Operand& rhs, float* out,
                       Index out_stride, const Store& store_ref) {
  const Store store = store_ref;
  constexpr Index kVectors = 4;
  const __m512 zero = _mm512_setzero_ps();
  for (Index first = 0; first < rows; first += 16 * kVectors) {
    __mmask16 lanes[kVectors];
    for (Index v = 0; v < kVectors; ++v)
      lanes[v] = first_lanes(rows - first - 16 * v);
    // lhs rows [first, first + 64) of each depth step, zeros past the rows.
    __m512 a[kDepth][kVectors];
    alignas(64) float column[16 * kVectors];
#pragma GCC unroll 4
    for (Index k = 0; k < kDepth; ++k) {
      const float* lhs_k = lhs.data + first * lhs.row_stride + k * lhs.col_stride;
      if (lhs.row_stride != 1) {
        for (Index r = 0; r < 16 * kVectors; ++r)
          column[r] = first + r < rows ? lhs_k[r * lhs.row_stride] : 0.0f;
        lhs_k = column;
      }
#pragma GCC unroll 4
      for (Index v = 0; v < kVectors; ++v)
        a[k][v] = _mm512_maskz_loadu_ps(lanes[v], lhs_k + 16 * v);
    }
    __m512 bias[kVectors] = {};
    if (store.bias != nullptr) {
      for (Index v = 0; v < kVectors; ++v)
        bias[v] = _mm512_maskz_loadu_ps(lanes[v], store.bias + first + 16 * v);
    }
    for (Index j = 0; j < cols; ++j) {
      const float* rhs_j = rhs.data + j * rhs.col_stride;
      __m512 acc[kVectors] = {zero, zero, zero, zero};
#pragma GCC unroll 4
      for (Index k = 0; k < kDepth; ++k) {
        const __m512 b = _mm512_set1_ps(rhs_j[k * rhs.row_stride]);
#pragma GCC unroll 4
        for (Index v = 0; v < kVectors; ++v)
          acc[v] = _mm512_fmadd_ps(a[k][v], b, acc[v]);
      }
      float* out_j = out + j * out_stride + first;
      const float* positive_j =
          store.positive_of + positive_column(store, j) * store.positive_stride + first;
#pragma GCC unroll 4
      for (Index v = 0; v < kVectors; ++v) {
        acc[v] =
            finish_vector(store, acc[v], lanes[v], out_j + 16 * v, bias[v], positive_j + 16 * v);
        _mm512_mask_storeu_ps(out_j + 16 * v, lanes[v], acc[v]);
      }
    }
  }
}

using NarrowDepthGemm = void (*)(Index, Index, const Operand&, const Operand&, float*, Index,
                                 const Store&);
constexpr NarrowDepthGemm kNarrowDepthGemms[kNarrowDepth] = {
    &narrow_depth_gemm<1>, &narrow_depth_gemm<2>, &narrow_depth_gemm<3>, &narrow_depth_gemm<4>};

// The sums of 16 vectors' lanes at once: lane L of the result is the sum of the 16 lanes of
// v[sum_slot(L)], added in the tree of _mm512_reduce_add_ps and of Eigen's predux (lane l with
// l + 8, then l + 4, l + 2, l + 1; float addition commutes), so each sum has the bits of that
// vector's own reduction, at a quarter of the shuffles of 16 separate ones.
constexpr int sum_slot(int lane) {
  return 4 * (lane % 4) + lane / 4;  // its own inverse
}
[[gnu::always_inline]] inline __m512 lane_sums(const __m512 (&v)[16]) {
  __m512 halves[8];  // lanes 0-7: v[2i]'s l + l+8; lanes 8-15: v[2i+1]'s
  for (int i = 0; i < 8; ++i) {
    halves[i] = _mm512_add_ps(_mm512_shuffle_f32x4(v[2 * i], v[2 * i + 1], 0x44),
                              _mm512_shuffle_f32x4(v[2 * i], v[2 * i + 1], 0xEE));
  }
  __m512 quarters[4];  // 128-bit lane q: v[4i + q]'s four sums of l + l+4
  for (int i = 0; i < 4; ++i) {
    quarters[i] = _mm512_add_ps(_mm512_shuffle_f32x4(halves[2 * i], halves[2 * i + 1], 0x88),
                                _mm512_shuffle_f32x4(halves[2 * i], halves[2 * i + 1], 0xDD));
  }
  __m512 pairs[2];  // 128-bit lane q: two sums of l + l+2 of v[8i + q], then of v[8i + 4 + q]
  for (int i = 0; i < 2; ++i) {
    pairs[i] = _mm512_add_ps(_mm512_shuffle_ps(quarters[2 * i], quarters[2 * i + 1], 0x44),
                             _mm512_shuffle_ps(quarters[2 * i], quarters[2 * i + 1], 0xEE));
  }
  // lane 4q + e: the sum of v[4e + q]
  return _mm512_add_ps(_mm512_shuffle_ps(pairs[0], pairs[1], 0x88),
                       _mm512_shuffle_ps(pairs[0], pairs[1], 0xDD));
}

// One vector of depth (the lanes of `lanes`) of every dot product of a group: item c kRows + i
// (column c, row i) accumulates in slot sum_slot(item).
template <Index kRows, Index kGroupCols>
[[gnu::always_inline]] inline void dot_step(const float* a_k, Index a_stride,
                                            const float* const (&b_cols)[kGroupCols], Index k,
                                            __mmask16 lanes, __m512 (&acc)[16]) {
  __m512 a_rows[kRows];
#pragma GCC unroll 8
  for (Index i = 0; i < kRows; ++i)
    a_rows[i] = _mm512_maskz_loadu_ps(lanes, a_k + i * a_stride);
#pragma GCC unroll 16
  for (Index c = 0; c < kGroupCols; ++c) {
    const __m512 b_k = _mm512_maskz_loadu_ps(lanes, b_cols[c] + k);
#pragma GCC unroll 8
    for (Index i = 0; i < kRows; ++i) {
      const int slot = sum_slot(static_cast<int>(c * kRows + i));
      acc[slot] = _mm512_fmadd_ps(a_rows[i], b_k, acc[slot]);
    }
  }
}

// out(i, j) (+)= a_i . b_j for kRows rows i (each a_i `depth` contiguous floats, a_stride
// apart) and `cols` columns j (b_j contiguous, b_stride apart): lanes run along the depth, each
// element one FMA chain over its vectors from zero, then its lanes summed in the fixed tree of
// lane_sums, so each element is the same arithmetic in any block of columns. A group of
// 16 / kRows columns fills the 16 sums of one lane_sums, ordered as a column-major kRows-row
// output holds them, so it is stored as one vector where the output's columns are adjacent.
// One row (a scalar head) adds +0 to each sum as Eigen's matrix-vector product does (0 + sum),
// which took those products before: the same bits.
template <Index kRows>
void dot_products(Index cols, Index depth, const float* a, Index a_stride, const float* b,
                  Index b_stride, float* out, Index out_stride, const Store& store_ref) {
  const Store store = store_ref;
  constexpr Index kGroupCols = 16 / kRows;
  const __mmask16 tail = first_lanes(depth % 16);
  alignas(64) float bias_lanes[16] = {};
  if (store.bias != nullptr) {
    for (Index item = 0; item < kGroupCols * kRows; ++item)
      bias_lanes[item] = store.bias[item % kRows];
  }
  const __m512 bias = _mm512_load_ps(bias_lanes);
  const __m512 zero = _mm512_setzero_ps();
  for (Index j0 = 0; j0 < cols; j0 += kGroupCols) {
    const Index group_cols = std::min(kGroupCols, cols - j0);
    // A group's missing columns repeat its first: computed, never stored.
    const float* b_cols[kGroupCols];
    for (Index c = 0; c < kGroupCols; ++c)
      b_cols[c] = b + (j0 + (c < group_cols ? c : 0)) * b_stride;
    __m512 acc[16];
#pragma GCC unroll 16
    for (int slot = 0; slot < 16; ++slot)
      acc[slot] = zero;
    Index k = 0;
    for (; k + 16 <= depth; k += 16)
      dot_step<kRows, kGroupCols>(a + k, a_stride, b_cols, k, 0xFFFF, acc);
    if (k < depth)
      dot_step<kRows, kGroupCols>(a + k, a_stride, b_cols, k, tail, acc);
    __m512 value = lane_sums(acc);
    if constexpr (kRows == 1)
      value = _mm512_add_ps(value, zero);
    const Index items = group_cols * kRows;
    if (out_stride == kRows) {
      float* dst = out + j0 * kRows;
      const __mmask16 stored = first_lanes(items);
      if (store.accumulate) {
        value = _mm512_add_ps(value, _mm512_maskz_loadu_ps(stored, dst));
      } else if (store.bias != nullptr) {
        value = _mm512_add_ps(value, bias);
        if (store.relu)
          value = _mm512_max_ps(zero, value);  // as the tiles: x if NaN or a zero
      }
      _mm512_mask_storeu_ps(dst, stored, value);
      continue;
    }
    alignas(64) float sums[16];
    _mm512_store_ps(sums, value);
    for (Index item = 0; item < items; ++item) {
      const Index i = item % kRows;
      float& dst = out[(j0 + item / kRows) * out_stride + i];
      dst = finish(store, sums[item], dst, i);
    }
  }
}

using DotProducts = void (*)(Index, Index, const float*, Index, const float*, Index, float*, Index,
                             const Store&);
template <std::size_t... kRows>
constexpr std::array<DotProducts, sizeof...(kRows)> dot_products_by_rows(
    std::index_sequence<kRows...>) {
  return {&dot_products<static_cast<Index>(kRows) + 1>...};
}
constexpr auto kDotProducts = dot_products_by_rows(std::make_index_sequence<kMinRows - 1>{});

// The same product, any shape the kernel takes. With fewer than kMinRows rows (a head's one or
// two outputs, a critic's input gradient for its few inputs) the tiles would waste most lanes:
// - when the columns of B are contiguous (y = w x, y = w^T g), dot products along the depth;
// - else (dW += g x^T: x's columns hold the output's columns) C^T = B^T A^T on the tiles, into
//   scratch, written back transposed: fma(a, b, c) = fma(b, a, c), so every element is the same
//   FMA chain as on the direct path, bit for bit.
void gemm(Index rows, Index cols, Index depth, const Operand& lhs, const Operand& rhs, float* out,
          Index out_stride, const Store& store) {
  // Grows once (per thread, or per piece of a WorkerPool run) to the largest product, then the
  // hot path allocates nothing. Looked up only by the paths that pack or copy: finding a
  // thread-local of a shared library is a call of its own (__tls_get_addr), on every product.
  const auto reserve = [](Index floats) -> float* {
    if (floats == 0)
      return nullptr;
    std::vector<float>& scratch = piece_scratch();
    if (scratch.size() < static_cast<std::size_t>(floats))
      scratch.resize(static_cast<std::size_t>(floats));
    return scratch.data();
  };
  // (A depth of 0, an empty product, stays on the tiles, which write 0 plus the store's step.)
  if (rows >= kMinRows && depth >= 1 && depth <= kNarrowDepth) {
    kNarrowDepthGemms[static_cast<std::size_t>(depth - 1)](rows, cols, lhs, rhs, out, out_stride,
                                                           store);
    return;
  }
  if (rows >= kMinRows) {
    float* const pack = reserve(packed_lhs_floats(rows, depth, lhs));
    tiled_gemm(rows, cols, depth, lhs, rhs, out, out_stride, store, pack);
    return;
  }
  if (rhs.row_stride == 1) {
    // Rows of A with a unit stride along the depth are read in place (w^T); w's rows are copied.
    const float* a = lhs.data;
    Index a_stride = lhs.row_stride;
    if (lhs.col_stride != 1) {
      float* const copy = reserve(rows * depth);
      for (Index i = 0; i < rows; ++i)
        for (Index k = 0; k < depth; ++k)
          copy[i * depth + k] = lhs.data[i * lhs.row_stride + k * lhs.col_stride];
      a = copy;
      a_stride = depth;
    }
    kDotProducts[static_cast<std::size_t>(rows - 1)](cols, depth, a, a_stride, rhs.data,
                                                     rhs.col_stride, out, out_stride, store);
    return;
  }
  const Operand lhs_t{rhs.data, rhs.col_stride, rhs.row_stride};  // B^T: unit row stride
  const Operand rhs_t{lhs.data, lhs.col_stride, lhs.row_stride};  // A^T
  float* const transposed = reserve(cols * rows);                 // C^T, cols x rows, column-major
  tiled_gemm(cols, rows, depth, lhs_t, rhs_t, transposed, cols, Store{}, nullptr);
  for (Index j = 0; j < cols; ++j) {
    float* out_j = out + j * out_stride;
    for (Index i = 0; i < rows; ++i)
      out_j[i] = finish(store, transposed[j + i * cols], out_j[i], i);
  }
}

// A single row or column (acting on one observation, a scalar head's weights) is a matrix-vector
// product: one FMA chain per output vector waits on the FMA latency, where Eigen's gemv splits
// the depth (it ran 1.4-2.8x the tiles there, `bcpo bench gemm`).
bool worth_the_kernel(Index rows, Index cols, Index /*depth*/) {
  return std::min(rows, cols) >= 2 && std::max(rows, cols) >= kMinRows;
}

// But one row (a scalar head: y = w x, or dx = w^T g for one input) by many columns over whole
// vectors of depth runs as the dot products, 3-4x Eigen's gemv there, with its bits (see
// dot_products). A depth with a partial vector stays on Eigen, whose tail order differs.
bool one_row_on_dot_products(Index rows, Index cols, Index depth) {
  return rows == 1 && cols >= kMinRows && depth >= 16 && depth % 16 == 0;
}
bool takes_contiguous_rhs(Index rows, Index cols, Index depth) {
  return worth_the_kernel(rows, cols, depth) || one_row_on_dot_products(rows, cols, depth);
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
  if (!takes_contiguous_rhs(w.rows(), x.cols(), w.cols())) {
    y.noalias() = w * x;
    return;
  }
  gemm(w.rows(), x.cols(), w.cols(), {w.data(), 1, w.outerStride()}, {x.data(), 1, x.outerStride()},
       y.data(), y.outerStride(), Store{});
}

void multiply_add_bias(const ConstFloatView& w, const ConstFloatView& x, const ConstFloatView& bias,
                       bool relu, FloatView y) {
  check_shape(y, w.rows(), x.cols(), "w x");
  check_bias(bias, w.rows());
  if (!takes_contiguous_rhs(w.rows(), x.cols(), w.cols())) {
    eigen_multiply_add_bias(w, x, bias, relu, y);
    return;
  }
  gemm(w.rows(), x.cols(), w.cols(), {w.data(), 1, w.outerStride()}, {x.data(), 1, x.outerStride()},
       y.data(), y.outerStride(), Store{.bias = bias.data(), .relu = relu});
}

void add_multiply_transposed_rhs(const ConstFloatView& g, const ConstFloatView& x, FloatView sum) {
  check_shape(sum, g.rows(), x.rows(), "g x^T");
  if (!worth_the_kernel(g.rows(), x.rows(), g.cols())) {
    sum.noalias() += g * x.transpose();
    return;
  }
  // x^T(k, j) = x(j, k)
  gemm(g.rows(), x.rows(), g.cols(), {g.data(), 1, g.outerStride()}, {x.data(), x.outerStride(), 1},
       sum.data(), sum.outerStride(), Store{.accumulate = true});
}

void multiply_transposed_lhs(const ConstFloatView& w, const ConstFloatView& g, FloatView y) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  if (!takes_contiguous_rhs(w.cols(), g.cols(), w.rows())) {
    y.noalias() = w.transpose() * g;
    return;
  }
  // w^T(i, k) = w(k, i)
  gemm(w.cols(), g.cols(), w.rows(), {w.data(), w.outerStride(), 1}, {g.data(), 1, g.outerStride()},
       y.data(), y.outerStride(), Store{});
}

void multiply_transposed_lhs_where_positive(const ConstFloatView& w, const ConstFloatView& g,
                                            const ConstFloatView& positive_of, FloatView y,
                                            std::span<const Eigen::Index> columns) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  check_positive_of(positive_of, y, columns);
  // The tiles and the narrow-depth path select as they store; the others (fewer than 8 rows,
  // Eigen's products) select in a pass after the product.
  if (!worth_the_kernel(w.cols(), g.cols(), w.rows()) || w.cols() < kMinRows) {
    multiply_transposed_lhs(w, g, y);
    keep_where_positive(positive_of, y, columns);
    return;
  }
  gemm(w.cols(), g.cols(), w.rows(), {w.data(), w.outerStride(), 1}, {g.data(), 1, g.outerStride()},
       y.data(), y.outerStride(),
       Store{.positive_of = positive_of.data(),
             .positive_stride = positive_of.outerStride(),
             .positive_columns = columns.empty() ? nullptr : columns.data()});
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

void multiply_add_bias(const ConstFloatView& w, const ConstFloatView& x, const ConstFloatView& bias,
                       bool relu, FloatView y) {
  check_shape(y, w.rows(), x.cols(), "w x");
  check_bias(bias, w.rows());
  eigen_multiply_add_bias(w, x, bias, relu, y);
}

void add_multiply_transposed_rhs(const ConstFloatView& g, const ConstFloatView& x, FloatView sum) {
  check_shape(sum, g.rows(), x.rows(), "g x^T");
  sum.noalias() += g * x.transpose();
}

void multiply_transposed_lhs(const ConstFloatView& w, const ConstFloatView& g, FloatView y) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  y.noalias() = w.transpose() * g;
}

void multiply_transposed_lhs_where_positive(const ConstFloatView& w, const ConstFloatView& g,
                                            const ConstFloatView& positive_of, FloatView y,
                                            std::span<const Eigen::Index> columns) {
  check_shape(y, w.cols(), g.cols(), "w^T g");
  check_positive_of(positive_of, y, columns);
  y.noalias() = w.transpose() * g;
  keep_where_positive(positive_of, y, columns);
}

#endif

}  // namespace bcpo::nn::fast_gemm
