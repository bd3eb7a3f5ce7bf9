// The worker pool behind train.threads: both pieces run, on two threads when asked, errors come
// back to the caller, nested calls run in order, and layers and Adam give the same bits with
// and without it.
#include <catch2/catch.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/float_mode.hpp"
#include "bcpo/nn/layers.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/parallel.hpp"

using bcpo::WorkerPool;
using Catch::Matchers::Contains;

TEST_CASE("a pool of two runs the second piece on another thread, a pool of one in order") {
  const auto caller = std::this_thread::get_id();
  for (int threads : {1, 2}) {
    WorkerPool pool(threads);
    CHECK(pool.threads() == threads);
    int on_worker = 0;
    for (int round = 0; round < 50; ++round) {
      std::thread::id first_on, second_on;
      int order = 0, first_at = -1, second_at = -1;
      pool.run(
          [&] {
            first_on = std::this_thread::get_id();
            first_at = order++;
            // Long enough for the worker to take the second piece (else the caller runs it).
            std::this_thread::sleep_for(std::chrono::microseconds(500));
          },
          [&] {
            second_on = std::this_thread::get_id();
            if (threads == 1)
              second_at = order++;
          });
      REQUIRE(first_on == caller);
      on_worker += second_on != caller ? 1 : 0;
      if (threads == 1)
        REQUIRE((first_at == 0 && second_at == 1));
    }
    if (threads == 2)
      CHECK(on_worker > 0);
    else
      CHECK(on_worker == 0);
  }
}

TEST_CASE("an error in either piece reaches the caller after both have stopped") {
  WorkerPool pool(2);
  std::atomic<bool> second_done{false};
  CHECK_THROWS_WITH(pool.run([] { throw std::runtime_error("first failed"); },
                             [&] {
                               std::this_thread::sleep_for(std::chrono::milliseconds(20));
                               second_done = true;
                             }),
                    "first failed");
  CHECK(second_done);
  CHECK_THROWS_WITH(pool.run([] {}, [] { throw bcpo::Error("second failed"); }), "second failed");
  // Both fail: the first's error wins; the pool still works afterwards.
  CHECK_THROWS_WITH(
      pool.run([] { throw std::runtime_error("a"); }, [] { throw std::runtime_error("b"); }), "a");
  int first = 0, second = 0;  // one each: the pieces must write disjoint data
  pool.run([&] { first = 1; }, [&] { second = 2; });
  CHECK(first + second == 3);
}

TEST_CASE("a run nested inside a piece runs its pieces in order on that thread") {
  WorkerPool pool(2);
  std::thread::id inner_first, inner_second, outer_second;
  pool.run([] {},
           [&] {
             outer_second = std::this_thread::get_id();
             pool.run([&] { inner_first = std::this_thread::get_id(); },
                      [&] { inner_second = std::this_thread::get_id(); });
           });
  CHECK(inner_first == outer_second);
  CHECK(inner_second == outer_second);
}

TEST_CASE("with more busy threads than cores every piece runs exactly once") {
  // Three pools of two on this machine's cores: workers lose their core, and the caller then
  // runs the second piece itself; each piece must still run once per call, never twice.
  constexpr int kCalls = 3000;
  std::vector<std::array<int, 2>> counts(3, {0, 0});
  std::vector<std::thread> users;
  for (int u = 0; u < 3; ++u) {
    users.emplace_back([&, u] {
      WorkerPool pool(2);
      for (int call = 0; call < kCalls; ++call) {
        pool.run([&] { ++counts[u][0]; }, [&] { ++counts[u][1]; });
      }
    });
  }
  for (auto& t : users)
    t.join();
  for (int u = 0; u < 3; ++u) {
    CHECK(counts[u][0] == kCalls);
    CHECK(counts[u][1] == kCalls);
  }
}

TEST_CASE("each piece has its own scratch buffer, whichever thread runs it") {
  // The GEMM kernel packs into piece_scratch(): a second piece the caller takes over from a
  // busy worker must find the buffer that piece warmed up, or it allocates (a flaky
  // no-allocation test under load was the symptom). Three pools on two cores force takeovers.
  constexpr int kCalls = 2000;
  std::vector<int> wrong(3, 0);
  std::vector<std::thread> users;
  for (int u = 0; u < 3; ++u) {
    users.emplace_back([&, u] {
      WorkerPool pool(2);
      std::vector<float>* const outside = &bcpo::piece_scratch();
      std::vector<float>* first = nullptr;
      std::vector<float>* second = nullptr;
      pool.run([&] { first = &bcpo::piece_scratch(); }, [&] { second = &bcpo::piece_scratch(); });
      for (int call = 0; call < kCalls; ++call) {
        std::vector<float>* a = nullptr;
        std::vector<float>* b = nullptr;
        pool.run([&] { a = &bcpo::piece_scratch(); }, [&] { b = &bcpo::piece_scratch(); });
        wrong[u] += (a != first) + (b != second);
      }
      wrong[u] += (first == second) + (first == outside) + (second == outside);
      wrong[u] += (&bcpo::piece_scratch() != outside);  // restored after the runs
    });
  }
  for (auto& t : users)
    t.join();
  for (int u = 0; u < 3; ++u)
    CHECK(wrong[u] == 0);
}

TEST_CASE("a pool of 0 or 3 threads is refused") {
  CHECK_THROWS_WITH(WorkerPool(0), Contains("threads must be 1 or 2"));
  CHECK_THROWS_WITH(WorkerPool(3), Contains("threads must be 1 or 2"));
  CHECK(bcpo::default_run_threads() >= 1);
  CHECK(bcpo::default_run_threads() <= bcpo::kMaxRunThreads);
}

namespace {
using MatrixF = bcpo::nn::Matrix<float>;

MatrixF random_matrix(Eigen::Index rows, Eigen::Index cols, bcpo::Rng& rng) {
  MatrixF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(rng.normal());
  return m;
}
}  // namespace

TEST_CASE("an MLP on a pool gives the same bits as on one thread: forward, infer, backward") {
  // Layer sizes and batches where every product can be split (each half 16 or more wide, a
  // backward pass of 2^21 multiply-adds or more) and where none can; odd widths put the split
  // off any tile edge. The wide network's first layer splits its weight gradient by rows.
  for (const auto& [input_dim, hidden] :
       {std::pair{Eigen::Index{19}, std::vector<Eigen::Index>{96, 80}},
        std::pair{Eigen::Index{150}, std::vector<Eigen::Index>{200, 176}}}) {
    bcpo::nn::MlpSpec spec;
    spec.input_dim = input_dim;
    spec.hidden = hidden;
    spec.output_dim = 7;
    WorkerPool pool(2);
    for (auto norm : {bcpo::nn::Norm::none, bcpo::nn::Norm::layernorm}) {
      for (auto activation :
           {bcpo::nn::Activation::relu, bcpo::nn::Activation::gelu, bcpo::nn::Activation::tanh}) {
        spec.norm = norm;
        spec.activation = activation;
        INFO(spec.describe());
        bcpo::Rng init_a(5), init_b(5), data(6);
        bcpo::nn::Mlp<float> a(spec, init_a), b(spec, init_b);
        b.set_pool(&pool);
        for (const Eigen::Index batch : {50, 33, 24, 97, 128}) {
          INFO("batch " << batch);
          const MatrixF x = random_matrix(input_dim, batch, data),
                        g = random_matrix(7, batch, data);
          MatrixF ya, yb;
          a.infer(x, ya);
          b.infer(x, yb);
          REQUIRE(ya == yb);
          REQUIRE(a.forward(x) == b.forward(x));
          // Every kind of backward pass: weights and inputs, weights only (the first layer's
          // weight gradient split by rows), inputs only (split by columns).
          for (const bcpo::nn::BackwardOptions options :
               {bcpo::nn::BackwardOptions{}, bcpo::nn::BackwardOptions{.need_input_grad = false},
                bcpo::nn::BackwardOptions{.accumulate_param_grads = false}}) {
            const MatrixF ga = a.backward(g, options);
            const MatrixF gb = b.backward(g, options);
            if (options.need_input_grad)
              REQUIRE(ga == gb);
            const auto pa = a.parameters(), pb = b.parameters();
            for (std::size_t i = 0; i < pa.size(); ++i)
              REQUIRE(pa[i]->grad == pb[i]->grad);  // accumulated over the passes
          }
        }
      }
    }
  }
}

TEST_CASE("Adam's step split over a pool gives the same bits as one thread") {
  // No tensor boundary lies near the middle of these values, so the halves meet inside the
  // 64 x 64 weight (as in an actor whose hidden layer holds most of its values).
  bcpo::Rng rng(9);
  std::vector<bcpo::nn::Parameter<float>> a, b;
  for (const auto& [rows, cols] :
       {std::pair{64, 17}, {64, 1}, {64, 64}, {64, 1}, {3, 64}, {3, 1}}) {
    const MatrixF value = random_matrix(rows, cols, rng);
    std::string name = "p";  // (`"p" + std::to_string` trips GCC 12's -Wrestrict, bug 105329)
    name += std::to_string(a.size());
    a.push_back({name, value, MatrixF::Zero(rows, cols)});
    b.push_back(a.back());
  }
  bcpo::nn::ParameterList<float> la, lb;
  for (std::size_t i = 0; i < a.size(); ++i) {
    la.push_back(&a[i]);
    lb.push_back(&b[i]);
  }
  bcpo::nn::Adam<float> one(la, {.lr = 1e-2, .max_grad_norm = 0.5});
  bcpo::nn::Adam<float> two(lb, {.lr = 1e-2, .max_grad_norm = 0.5});
  WorkerPool pool(2);
  for (int step = 0; step < 5; ++step) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      a[i].grad = random_matrix(a[i].value.rows(), a[i].value.cols(), rng);
      b[i].grad = a[i].grad;
    }
    CHECK(one.step() == two.step(&pool));
    for (std::size_t i = 0; i < a.size(); ++i)
      REQUIRE(a[i].value == b[i].value);
  }
}

namespace {
// Half of the smallest normal float: a subnormal unless the thread flushes it to zero. Through
// a volatile, so the compiler cannot fold it at build time.
float halve_smallest_normal() {
  volatile float smallest = std::numeric_limits<float>::min();
  return smallest * 0.5f;
}
}  // namespace

TEST_CASE("FlushDenormals flushes subnormals inside its scope and restores the mode after") {
  if (!bcpo::can_flush_denormals()) {
    WARN("this build's CPU has no flush-to-zero mode: nothing to test");
    return;
  }
  const std::uint32_t before = bcpo::float_mode();
  REQUIRE_FALSE(bcpo::flushes_denormals());
  CHECK(halve_smallest_normal() > 0.0f);
  {
    const bcpo::FlushDenormals flush;
    CHECK(bcpo::flushes_denormals());
    CHECK(halve_smallest_normal() == 0.0f);
    {
      const bcpo::FlushDenormals nested;  // already flushing: leaves the mode alone
      CHECK(bcpo::flushes_denormals());
    }
    CHECK(bcpo::flushes_denormals());
  }
  CHECK(bcpo::float_mode() == before);
  CHECK(halve_smallest_normal() > 0.0f);
  {
    const bcpo::FlushDenormals off(false);
    CHECK_FALSE(bcpo::flushes_denormals());
  }
}

TEST_CASE("the pool runs the second piece in the caller's floating-point mode") {
  if (!bcpo::can_flush_denormals()) {
    WARN("this build's CPU has no flush-to-zero mode: nothing to test");
    return;
  }
  WorkerPool pool(2);
  for (const bool flush : {true, false, true}) {
    const bcpo::FlushDenormals scope(flush);
    int on_worker = 0, matched = 0;
    for (int round = 0; round < 20; ++round) {
      bool second_flushed = !flush;
      float second_value = -1;
      std::thread::id second_on;
      pool.run([] { std::this_thread::sleep_for(std::chrono::microseconds(500)); },
               [&] {
                 second_on = std::this_thread::get_id();
                 second_flushed = bcpo::flushes_denormals();
                 second_value = halve_smallest_normal();
               });
      on_worker += second_on != std::this_thread::get_id() ? 1 : 0;
      matched += second_flushed == flush && (second_value == 0.0f) == flush ? 1 : 0;
    }
    CHECK(on_worker > 0);  // the worker ran some of them (else this tests nothing)
    CHECK(matched == 20);
  }
}
