#pragma once
// Replaces every replaceable form of the global operator new and delete with malloc/free plus a
// counter, so a test can check that a hot path does not allocate. All forms, the nothrow,
// array, sized and aligned ones included: a form left out would come from the C++ runtime (or
// from AddressSanitizer's), and memory it allocated would be freed here with free(), which ASan
// reports as an alloc-dealloc mismatch. Include it in exactly one source file of a test binary.
// (Eigen allocates with malloc, which this does not see.)
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace bcpo::test {

inline std::atomic<long> g_heap_allocations{0};

inline long heap_allocations() {
  return g_heap_allocations.load(std::memory_order_relaxed);
}

inline void* counted_alloc(std::size_t size, std::size_t alignment) noexcept {
  g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  if (size == 0)
    size = 1;
  if (alignment <= alignof(std::max_align_t))
    return std::malloc(size);
  // aligned_alloc wants a multiple of the alignment.
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}

inline void* counted_alloc_or_throw(std::size_t size, std::size_t alignment) {
  if (void* p = counted_alloc(size, alignment))
    return p;
  throw std::bad_alloc();
}

}  // namespace bcpo::test

// GCC 12 reports the replaced pairs as mismatched wherever it inlines std::allocator (a false
// positive: both sides are this file's malloc/free).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpragmas"
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t size) {
  return bcpo::test::counted_alloc_or_throw(size, 0);
}
void* operator new[](std::size_t size) {
  return bcpo::test::counted_alloc_or_throw(size, 0);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return bcpo::test::counted_alloc(size, 0);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return bcpo::test::counted_alloc(size, 0);
}
void* operator new(std::size_t size, std::align_val_t alignment) {
  return bcpo::test::counted_alloc_or_throw(size, static_cast<std::size_t>(alignment));
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return bcpo::test::counted_alloc_or_throw(size, static_cast<std::size_t>(alignment));
}
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return bcpo::test::counted_alloc(size, static_cast<std::size_t>(alignment));
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return bcpo::test::counted_alloc(size, static_cast<std::size_t>(alignment));
}

void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}

#pragma GCC diagnostic pop
