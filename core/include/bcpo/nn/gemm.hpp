#pragma once
// The float matrix products of the dense layers, on an AVX-512 kernel of our own where it pays.
//
// Eigen 3.4's float GEMM (a 48 x 4 register tile) reached 140-150 GFLOP/s on the agents' layer
// shapes (256 x 256 weights, batch 128) on a core whose FMA peak is about 210 GFLOP/s; a 32 x 12
// tile that reads both operands in place (packing only a transposed left operand) reaches
// 185-205 (docs/performance.md, `bcpo bench gemm`). Products with fewer than 8 output rows (an
// actor's or a critic's head, a critic's input gradient) run as dot products or transposed on
// the tiles, a narrower tile takes the last columns, and products over 1-4 depth steps (a first
// layer over a few inputs) keep their left operand in registers. A single column (a batch of
// one), a single row over a depth that is not a multiple of 16 or in a weight gradient,
// products under 8 x 8 and builds without AVX-512 go to Eigen, so callers never choose.
// Linear<float> uses these; plugins may too.
#include <Eigen/Core>

#include "bcpo/export.hpp"

namespace bcpo::nn::fast_gemm {

using FloatMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
// Column-major views with unit inner stride: whole matrices or blocks of leading columns.
using ConstFloatView = Eigen::Ref<const FloatMatrix>;
using FloatView = Eigen::Ref<FloatMatrix>;

// The output has the product's shape already (bcpo::Error otherwise) and aliases no input.
// y = w x
BCPO_API void multiply(const ConstFloatView& w, const ConstFloatView& x, FloatView y);
// y = w x + bias (a column, one entry per row), then max(0, y) when `relu`: a dense layer's
// forward pass, the bias and ReLU applied as the kernel stores each tile instead of in two more
// passes over y. The same bits as multiply() followed by y.colwise() += bias and y.max(0).
BCPO_API void multiply_add_bias(const ConstFloatView& w, const ConstFloatView& x,
                                const ConstFloatView& bias, bool relu, FloatView y);
// sum += g x^T
BCPO_API void add_multiply_transposed_rhs(const ConstFloatView& g, const ConstFloatView& x,
                                          FloatView sum);
// y = w^T g
BCPO_API void multiply_transposed_lhs(const ConstFloatView& w, const ConstFloatView& g,
                                      FloatView y);

// Whether this build has the AVX-512 kernel (else all three are Eigen products).
BCPO_API bool available();
// Whether all three products of a layer of that shape go to the kernel (a one-row product may go
// to it where this says false). Each output element of the kernel depends only on its row of the
// left operand, its column of the right one and whether the product has fewer than 8 rows (or
// one), so a product the kernel takes may be split into blocks of columns it also takes, or into
// blocks of 8 or more rows, without changing a bit (the layers do that across two threads);
// Eigen's blocking gives no such promise.
BCPO_API bool uses_kernel(Eigen::Index rows, Eigen::Index cols, Eigen::Index depth);

}  // namespace bcpo::nn::fast_gemm
