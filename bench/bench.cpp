#include "bench.hpp"

#include <algorithm>

#include <Eigen/Core>

#if defined(__AVX512F__) || defined(__FMA__)
#include <immintrin.h>
#endif

#include "bcpo/nn/gemm.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"

namespace bcpo::bench {

double median_seconds_per_iteration(const std::function<void()>& body, int iterations,
                                    int repeats) {
  std::vector<double> samples;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i)
      body();
    const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
    samples.push_back(elapsed.count() / iterations);
  }
  std::sort(samples.begin(), samples.end());
  return samples[samples.size() / 2];
}

Figures mlp_bench(const MlpBenchOptions& o) {
  using MatrixF = nn::Matrix<float>;
  Rng rng(1);
  nn::MlpSpec spec;
  spec.input_dim = o.input_dim;
  for (int h : o.hidden)
    spec.hidden.push_back(h);
  spec.output_dim = o.output_dim;
  spec.activation = nn::Activation::relu;
  nn::Mlp<float> mlp(spec, rng);
  nn::Adam<float> adam(mlp.parameters(), {});
  const MatrixF x = MatrixF::Random(o.input_dim, o.batch);
  const MatrixF grad = MatrixF::Random(o.output_dim, o.batch) * 1e-3f;

  // The same GEMMs, plain Eigen, preallocated.
  std::vector<int> widths{o.input_dim};
  for (int h : o.hidden)
    widths.push_back(h);
  widths.push_back(o.output_dim);
  struct Gemms {
    MatrixF w, dw, in, out, dout, din;
  };
  std::vector<Gemms> layers;
  double flops = 0;
  for (std::size_t i = 0; i + 1 < widths.size(); ++i) {
    const int in = widths[i], out = widths[i + 1];
    layers.push_back({MatrixF::Random(out, in), MatrixF::Zero(out, in),
                      MatrixF::Random(in, o.batch), MatrixF::Zero(out, o.batch),
                      MatrixF::Random(out, o.batch), MatrixF::Zero(in, o.batch)});
    flops += 3.0 * 2.0 * in * out * o.batch;  // forward, weight gradient, input gradient
  }
  const auto gemm_step = [&] {
    for (auto& l : layers) {
      l.out.noalias() = l.w * l.in;
      l.dw.noalias() += l.dout * l.in.transpose();
      l.din.noalias() = l.w.transpose() * l.dout;
    }
  };
  const auto mlp_step = [&] {
    adam.zero_grad();
    mlp.forward(x);
    mlp.backward(grad);  // input gradient of every layer, as the GEMM reference counts
    adam.step();
  };
  // Warm up both (first-call allocations, caches), then measure them interleaved.
  gemm_step();
  mlp_step();
  double gemm_seconds = 0, mlp_seconds = 0;
  std::vector<double> g, m;
  for (int r = 0; r < o.repeats; ++r) {
    g.push_back(median_seconds_per_iteration(gemm_step, o.iterations, 1));
    m.push_back(median_seconds_per_iteration(mlp_step, o.iterations, 1));
  }
  std::sort(g.begin(), g.end());
  std::sort(m.begin(), m.end());
  gemm_seconds = g[g.size() / 2];
  mlp_seconds = m[m.size() / 2];
  const double mlp_gflops = flops / mlp_seconds * 1e-9;
  const double gemm_gflops = flops / gemm_seconds * 1e-9;
  return {{"mlp_gflops", mlp_gflops},
          {"eigen_gemm_gflops", gemm_gflops},
          {"ratio", mlp_gflops / gemm_gflops},
          {"mlp_updates_per_second", 1.0 / mlp_seconds},
          {"parameters", static_cast<double>(mlp.num_parameters())},
          {"gflop_per_update", flops * 1e-9}};
}

namespace {
// GFLOP/s of independent FMAs on one core, the kernel's ceiling: 24 vector accumulators, enough
// to cover the FMA units' latency. 0 where the build has neither AVX-512 nor FMA.
double fma_peak_gflops(int repeats) {
#if defined(__AVX512F__) || defined(__FMA__)
#if defined(__AVX512F__)
  using Vector = __m512;
  constexpr int kLanes = 16;
  const auto broadcast = [](float v) { return _mm512_set1_ps(v); };
  const auto fma = [](Vector a, Vector b, Vector c) { return _mm512_fmadd_ps(a, b, c); };
  const auto store = [](float* to, Vector a) { _mm512_storeu_ps(to, a); };
#else
  using Vector = __m256;
  constexpr int kLanes = 8;
  const auto broadcast = [](float v) { return _mm256_set1_ps(v); };
  const auto fma = [](Vector a, Vector b, Vector c) { return _mm256_fmadd_ps(a, b, c); };
  const auto store = [](float* to, Vector a) { _mm256_storeu_ps(to, a); };
#endif
  constexpr int kAccumulators = 24;
  constexpr long kRounds = 2000000;
  volatile float sink = 0;
  const auto body = [&] {
    Vector acc[kAccumulators];
    for (int i = 0; i < kAccumulators; ++i)
      acc[i] = broadcast(1.0f + 1e-7f * static_cast<float>(i));
    const Vector scale = broadcast(0.9999999f), shift = broadcast(1e-7f);
    for (long r = 0; r < kRounds; ++r) {
#pragma GCC unroll 24
      for (int i = 0; i < kAccumulators; ++i)
        acc[i] = fma(acc[i], scale, shift);
    }
    // Read every accumulator, so that none of the work can be dropped.
    float lanes[kLanes], total = 0;
    for (int i = 0; i < kAccumulators; ++i) {
      store(lanes, acc[i]);
      for (float v : lanes)
        total += v;
    }
    sink = sink + total;
  };
  const double seconds = median_seconds_per_iteration(body, 1, repeats);
  return 2.0 * kLanes * kAccumulators * static_cast<double>(kRounds) / seconds * 1e-9;
#else
  (void)repeats;
  return 0;
#endif
}
}  // namespace

Figures gemm_bench(const GemmBenchOptions& o) {
  using MatrixF = nn::Matrix<float>;
  const MatrixF w = MatrixF::Random(o.rows, o.depth);
  const MatrixF x = MatrixF::Random(o.depth, o.cols);
  const MatrixF g = MatrixF::Random(o.rows, o.cols);
  MatrixF y(o.rows, o.cols), weight_grad = MatrixF::Zero(o.rows, o.depth),
                             input_grad(o.depth, o.cols);
  struct Peer {
    const char* product;
    std::function<void()> kernel, eigen;
  };
  const std::vector<Peer> peers{
      {"forward", [&] { nn::fast_gemm::multiply(w, x, y); }, [&] { y.noalias() = w * x; }},
      {"weight_grad", [&] { nn::fast_gemm::add_multiply_transposed_rhs(g, x, weight_grad); },
       [&] { weight_grad.noalias() += g * x.transpose(); }},
      {"input_grad", [&] { nn::fast_gemm::multiply_transposed_lhs(w, g, input_grad); },
       [&] { input_grad.noalias() = w.transpose() * g; }},
  };
  const double flops = 2.0 * static_cast<double>(o.rows) * o.depth * o.cols;
  Figures figures;
  double kernel_total = 0, eigen_total = 0;
  for (const auto& peer : peers) {
    peer.kernel();
    peer.eigen();
    // Interleaved repeats, so both see the same load.
    std::vector<double> k, e;
    for (int r = 0; r < o.repeats; ++r) {
      k.push_back(median_seconds_per_iteration(peer.kernel, o.iterations, 1));
      e.push_back(median_seconds_per_iteration(peer.eigen, o.iterations, 1));
    }
    std::sort(k.begin(), k.end());
    std::sort(e.begin(), e.end());
    const double kernel_seconds = k[k.size() / 2], eigen_seconds = e[e.size() / 2];
    kernel_total += kernel_seconds;
    eigen_total += eigen_seconds;
    figures.emplace_back(std::string(peer.product) + "_kernel_gflops",
                         flops / kernel_seconds * 1e-9);
    figures.emplace_back(std::string(peer.product) + "_eigen_gflops", flops / eigen_seconds * 1e-9);
  }
  figures.emplace_back("kernel_to_eigen_speed", eigen_total / kernel_total);
  // The three products together on the kernel against the core's FMA ceiling.
  const double peak = fma_peak_gflops(o.repeats);
  figures.emplace_back("fma_peak_gflops", peak);
  figures.emplace_back("kernel_share_of_peak",
                       peak > 0 ? 3 * flops / kernel_total * 1e-9 / peak : 0.0);
  figures.emplace_back("kernel_built", nn::fast_gemm::available() ? 1.0 : 0.0);
  figures.emplace_back("rows", static_cast<double>(o.rows));
  figures.emplace_back("depth", static_cast<double>(o.depth));
  figures.emplace_back("cols", static_cast<double>(o.cols));
  return figures;
}

}  // namespace bcpo::bench
