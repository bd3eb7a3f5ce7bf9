#pragma once
// Products of the layers' kernel that only the core's layers use (not part of the installed SDK).
#include <span>

#include "bcpo/nn/gemm.hpp"

namespace bcpo::nn::fast_gemm {

// y = w^T g where positive_of > 0, +0 elsewhere (positive_of has y's shape): a layer's input
// gradient through the ReLU of the layer below, whose output positive_of is. The select is
// applied as the kernel stores each tile, instead of in a pass of its own over y; the same bits
// as the product followed by that layer's (positive_of > 0).select(y, 0).
void multiply_transposed_lhs_where_positive(const ConstFloatView& w, const ConstFloatView& g,
                                            const ConstFloatView& positive_of, FloatView y);

// The same where the output's columns are some columns of positive_of's batch: column j of y
// selects by column columns[j] (Linear::backward_columns).
void multiply_transposed_lhs_where_positive_columns(const ConstFloatView& w,
                                                    const ConstFloatView& g,
                                                    const ConstFloatView& positive_of,
                                                    std::span<const Eigen::Index> columns,
                                                    FloatView y);

}  // namespace bcpo::nn::fast_gemm
