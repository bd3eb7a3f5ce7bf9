#pragma once
// Products of the layers' kernel that only the core's layers use (not part of the installed SDK).
#include <span>

#include "bcpo/nn/gemm.hpp"

namespace bcpo::nn::fast_gemm {

// y = w^T g where positive_of > 0, +0 elsewhere: a layer's input gradient through the ReLU of
// the layer below, whose output positive_of is. Column j of y selects by column j of
// positive_of (which then has y's shape), or by column columns[j] where columns are named (y's
// columns are some of the batch's: Linear::backward_columns). The select is applied as the
// kernel stores each tile, instead of in a pass of its own over y; the same bits as the product
// followed by that layer's (positive_of > 0).select(y, 0).
void multiply_transposed_lhs_where_positive(const ConstFloatView& w, const ConstFloatView& g,
                                            const ConstFloatView& positive_of, FloatView y,
                                            std::span<const Eigen::Index> columns = {});

}  // namespace bcpo::nn::fast_gemm
