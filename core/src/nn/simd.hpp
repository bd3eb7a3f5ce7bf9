#pragma once
// AVX-512 helpers shared by the core's hand-written loops (gemm.cpp, layers.cpp, tensor.cpp);
// internal, not part of the installed SDK.
#if defined(__AVX512F__)
#include <immintrin.h>

#include <Eigen/Core>

namespace bcpo::nn::simd {

// The first `count` of a vector's 16 float lanes (all of them from 16 on, none at 0 or below):
// the mask of a loop's last, partial vector.
inline __mmask16 first_lanes(Eigen::Index count) {
  if (count >= 16)
    return 0xFFFF;
  return count <= 0 ? 0 : static_cast<__mmask16>((1u << count) - 1);
}

}  // namespace bcpo::nn::simd
#endif
