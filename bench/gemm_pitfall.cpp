// Eigen's GEMM packing-buffer pitfall, measured in isolation. Built WITHOUT the project's
// EIGEN_STACK_ALLOCATION_LIMIT so that Eigen heap-allocates its packing buffers above 128 KiB
// on every product, as it does by default; prints the rate with glibc's default malloc
// settings, then after raising the mmap and trim thresholds (the run-time alternative fix).
// Usage: bcpo_gemm_pitfall [n] [iterations] [repeats]
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <Eigen/Core>

namespace {
double median_gflops(int n, int iterations, int repeats) {
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n);
  const Eigen::MatrixXf b = Eigen::MatrixXf::Random(n, n);
  Eigen::MatrixXf c(n, n);
  c.noalias() = a * b;
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i)
      c.noalias() = a * b;
    const std::chrono::duration<double> s = std::chrono::steady_clock::now() - start;
    rates.push_back(2.0 * n * n * n * iterations / s.count() * 1e-9);
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 256;
  const int iterations = argc > 2 ? std::atoi(argv[2]) : 200;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 7;
  std::printf("n: %d\n", n);
  std::printf("eigen_stack_allocation_limit: %d\n", EIGEN_STACK_ALLOCATION_LIMIT);
  std::printf("gemm_gflops_default_malloc: %.1f\n", median_gflops(n, iterations, repeats));
  // Keep freed blocks in the heap instead of returning them to the kernel each time.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
  std::printf("gemm_gflops_mallopt: %.1f\n", median_gflops(n, iterations, repeats));
  return 0;
}
