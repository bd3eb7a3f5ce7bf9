#pragma once
// A thread's floating-point mode: whether subnormal floats are flushed to zero.
//
// Why it matters: when a unit's gradient is exactly zero (a dead ReLU), Adam's moments decay
// geometrically into the subnormal range (below 1.18e-38) and the second moment stays there
// for thousands of updates (it shrinks by beta2 = 0.999 per update). On x86 an arithmetic
// operation on a subnormal takes a microcode assist of about a hundred cycles, and Adam became
// a third of a small-network SAC run (docs/performance.md, "Subnormal floats"). Compilers'
// -Ofast sets the same mode for a whole program; here it is scoped to the networks' updates
// (train.flush_denormals), so the physics and everything else keep IEEE arithmetic.
//
// What flushing can change: a value below 1.18e-38 becomes 0 where it is made or read. Added
// to a normal float it would vanish in the rounding anyway unless that float is itself below
// about 2e-31 (2^24 times as large); an Adam moment that small moves a parameter by at most
// lr x 1e-38 / eps (about 1e-33 at lr 1e-3, eps 1e-8). So a result changes only through
// values of that size; no result of the main job or the benchmarks did (docs/performance.md).
#include <cstdint>

#include "bcpo/export.hpp"

namespace bcpo {

// Whether this build can flush subnormals (x86 with SSE: the MXCSR register). Elsewhere the
// functions below do nothing and flushes_denormals() is false.
BCPO_API bool can_flush_denormals();

// This thread's mode bits (MXCSR's control bits on x86, without its sticky exception flags; 0
// elsewhere), and setting them: WorkerPool gives each
// piece the mode of the thread that posted it, so a result never depends on which thread ran it.
BCPO_API std::uint32_t float_mode();
BCPO_API void set_float_mode(std::uint32_t mode);

// Whether this thread now flushes subnormal results to zero and reads subnormal inputs as zero.
BCPO_API bool flushes_denormals();

// For its lifetime, this thread flushes subnormals to zero (when `enabled`); the previous mode
// comes back at the end of the scope.
class BCPO_API FlushDenormals {
 public:
  explicit FlushDenormals(bool enabled = true);
  ~FlushDenormals();
  FlushDenormals(const FlushDenormals&) = delete;
  FlushDenormals& operator=(const FlushDenormals&) = delete;

 private:
  std::uint32_t previous_ = 0;
  bool changed_ = false;
};

}  // namespace bcpo
