// After the first call with a given batch size, forward, backward and the optimizer step do not
// touch the heap. This executable interposes malloc and friends (the executable's definitions
// take precedence over libc's for every library, the core included) and counts every call,
// so Eigen's internal buffers (GEMM packing, temporaries) are counted too.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstddef>

#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/parallel.hpp"

namespace {
std::atomic<long> allocations{0};
void count() {
  allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  count();
  *out = __libc_memalign(alignment, n);
  return *out != nullptr ? 0 : 12;  // ENOMEM
}
}

TEST_CASE("the allocation counter sees Eigen's heap allocations") {
  const long before = allocations.load();
  bcpo::nn::Matrix<float> m(64, 64);
  m.setZero();
  CHECK(allocations.load() > before);
}

TEST_CASE("forward, backward and Adam allocate nothing after the first call, on 1 or 2 threads") {
  using MatrixF = bcpo::nn::Matrix<float>;
  bcpo::Rng rng(1);
  bcpo::WorkerPool pool(2);
  for (auto [norm, threads] : {std::pair{bcpo::nn::Norm::none, &pool},
                               {bcpo::nn::Norm::layernorm, &pool},
                               {bcpo::nn::Norm::none, static_cast<bcpo::WorkerPool*>(nullptr)}}) {
    bcpo::nn::Mlp<float> mlp({.input_dim = 256,
                              .hidden = {256, 256},
                              .output_dim = 256,
                              .norm = norm,
                              .activation = bcpo::nn::Activation::gelu},
                             rng);
    mlp.set_pool(threads);
    bcpo::nn::Adam<float> adam(mlp.parameters(), {.max_grad_norm = 1.0});
    const MatrixF x = MatrixF::Random(256, 128);
    const MatrixF g = MatrixF::Random(256, 128);
    const auto iteration = [&] {
      adam.zero_grad();
      mlp.forward(x);
      mlp.backward(g, {.need_input_grad = false});
      adam.step(threads);
    };
    INFO("layernorm " << (norm == bcpo::nn::Norm::layernorm) << ", pool " << (threads != nullptr));
    iteration();
    const float* output = mlp.forward(x).data();
    const long before = allocations.load();
    for (int i = 0; i < 5; ++i)
      iteration();
    CHECK(allocations.load() - before == 0);
    CHECK(mlp.forward(x).data() == output);
  }
}
