#include "bcpo/float_mode.hpp"

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define BCPO_HAS_MXCSR 1
#endif

namespace bcpo {

namespace {
#ifdef BCPO_HAS_MXCSR
// MXCSR's flush-to-zero (results) and denormals-are-zero (inputs) bits.
constexpr std::uint32_t kFlushToZero = 0x8000;
constexpr std::uint32_t kDenormalsAreZero = 0x0040;
constexpr std::uint32_t kFlushBits = kFlushToZero | kDenormalsAreZero;
// The low six bits are sticky exception flags, not mode: they stay as the thread's arithmetic
// left them.
constexpr std::uint32_t kStatusFlags = 0x3f;
#endif
}  // namespace

bool can_flush_denormals() {
#ifdef BCPO_HAS_MXCSR
  return true;
#else
  return false;
#endif
}

std::uint32_t float_mode() {
#ifdef BCPO_HAS_MXCSR
  return _mm_getcsr() & ~kStatusFlags;
#else
  return 0;
#endif
}

void set_float_mode([[maybe_unused]] std::uint32_t mode) {
#ifdef BCPO_HAS_MXCSR
  _mm_setcsr((_mm_getcsr() & kStatusFlags) | (mode & ~kStatusFlags));
#endif
}

bool flushes_denormals() {
#ifdef BCPO_HAS_MXCSR
  return (float_mode() & kFlushBits) == kFlushBits;
#else
  return false;
#endif
}

FlushDenormals::FlushDenormals(bool enabled) {
#ifdef BCPO_HAS_MXCSR
  previous_ = float_mode();
  const std::uint32_t wanted = previous_ | kFlushBits;
  if (enabled && wanted != previous_) {
    set_float_mode(wanted);
    changed_ = true;
  }
#else
  (void)enabled;
#endif
}

FlushDenormals::~FlushDenormals() {
  if (changed_)
    set_float_mode(previous_);
}

}  // namespace bcpo
