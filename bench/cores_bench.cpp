// What it costs to move data between the two threads of a run (train.threads = 2): the figures
// behind the choices of what runs beside what in the agents (docs/performance.md).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/parallel.hpp"
#include "bench.hpp"

namespace bcpo::bench {

namespace {

using Clock = std::chrono::steady_clock;

// Sum of the buffer in 16 independent lanes (a vector's worth), so that a pass is limited by
// memory, not by one chain of additions. The buffer holds a multiple of 16 floats.
float sum_of(const std::vector<float>& buffer) {
  float lanes[16] = {};
  for (std::size_t i = 0; i < buffer.size(); i += 16) {
    for (std::size_t j = 0; j < 16; ++j)
      lanes[j] += buffer[i + j];
  }
  float sum = 0;
  for (float lane : lanes)
    sum += lane;
  return sum;
}

// What the partner thread does to the buffer before the timed thread's pass.
enum class PartnerDoes : std::uint8_t { nothing, reads, writes };

// A partner thread that touches the buffer on request, so that the timed thread's next pass
// finds the lines where that left them (in its own cache, shared with the other core, or
// modified by it).
class Partner {
 public:
  explicit Partner(std::vector<float>& buffer) : buffer_(buffer), thread_([this] { loop(); }) {}
  ~Partner() {
    request_.store(kStop, std::memory_order_release);
    thread_.join();
  }
  Partner(const Partner&) = delete;
  Partner& operator=(const Partner&) = delete;

  // Returns once the partner has done `what` to the whole buffer.
  void touch(PartnerDoes what) {
    if (what == PartnerDoes::nothing)
      return;
    done_.store(false, std::memory_order_relaxed);
    request_.store(what == PartnerDoes::reads ? kRead : kWrite, std::memory_order_release);
    while (!done_.load(std::memory_order_acquire)) {
    }
  }
  float sink() const { return sink_; }

 private:
  static constexpr int kIdle = 0, kRead = 1, kWrite = 2, kStop = 3;
  void loop() {
    for (;;) {
      int request = request_.load(std::memory_order_acquire);
      if (request == kIdle)
        continue;
      if (request == kStop)
        return;
      float sum = 0;
      if (request == kRead) {
        sum = sum_of(buffer_);
      } else {
        for (float& x : buffer_)
          x += 1.0f;
      }
      sink_ += sum;
      request_.store(kIdle, std::memory_order_relaxed);
      done_.store(true, std::memory_order_release);
    }
  }
  std::vector<float>& buffer_;
  std::atomic<int> request_{kIdle};
  std::atomic<bool> done_{false};
  float sink_ = 0;
  std::thread thread_;
};

// Median seconds of one pass of `pass` over the buffer after the partner did `what`.
template <typename Pass>
double median_pass_seconds(Partner& partner, PartnerDoes what, int repeats, Pass&& pass) {
  std::vector<double> samples;
  for (int r = 0; r < repeats; ++r) {
    partner.touch(what);
    const auto start = Clock::now();
    pass();
    samples.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(samples.begin(), samples.end());
  return samples[samples.size() / 2];
}

}  // namespace

Figures cores_bench(const CoresBenchOptions& o) {
  if (std::thread::hardware_concurrency() < 2)
    throw Error("bench cores: this machine has one core; there is nothing to move between two");
  const auto floats = static_cast<std::size_t>(o.kilobytes) * 1024 / sizeof(float);
  std::vector<float> buffer(floats, 1.0f);
  float sum = 0, partner_sum = 0;
  const auto read = [&] { sum += sum_of(buffer); };
  const auto write = [&] {
    for (float& x : buffer)
      x = x * 0.5f + 1.0f;
  };
  const double bytes = static_cast<double>(floats * sizeof(float));
  const auto gbps = [&](double seconds) { return bytes / seconds * 1e-9; };
  double read_own = 0, read_theirs = 0, write_own = 0, write_read_by_them = 0;
  {
    // The partner spins on the other core while it lives: gone before the pool is timed.
    Partner partner(buffer);
    read();  // warms both caches and the pages
    partner.touch(PartnerDoes::reads);
    read_own = median_pass_seconds(partner, PartnerDoes::nothing, o.repeats, read);
    read_theirs = median_pass_seconds(partner, PartnerDoes::writes, o.repeats, read);
    write_own = median_pass_seconds(partner, PartnerDoes::nothing, o.repeats, write);
    write_read_by_them = median_pass_seconds(partner, PartnerDoes::reads, o.repeats, write);
    partner_sum = partner.sink();
  }

  // A WorkerPool run whose first piece works o.piece_microseconds and whose second does
  // nothing: its time over that is what a split costs by itself (posting, waking, waiting), and
  // how often the worker took the second piece before the caller was done with the first (else
  // the caller runs it: pieces shorter than the worker's reaction are not worth splitting).
  WorkerPool pool(2);
  const auto caller = std::this_thread::get_id();
  int on_worker = 0, runs = 0;
  const auto piece = std::chrono::duration<double, std::micro>(o.piece_microseconds);
  const auto busy = [&] {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(piece);
    while (Clock::now() < until) {
    }
  };
  const double pair_seconds = median_seconds_per_iteration(
      [&] {
        pool.run(busy, [&] { on_worker += std::this_thread::get_id() != caller ? 1 : 0; });
        ++runs;
      },
      std::max(1, static_cast<int>(20000.0 / (1.0 + o.piece_microseconds))), o.repeats);

  // The sums go nowhere: this keeps the compiler from dropping the reads.
  float sums = sum + partner_sum;
  asm volatile("" : : "r"(&sums) : "memory");
  const double lines = bytes / 64.0;
  return {{"kilobytes", static_cast<double>(o.kilobytes)},
          {"read_own_writes_gbps", gbps(read_own)},
          {"read_other_core_writes_gbps", gbps(read_theirs)},
          {"write_own_lines_gbps", gbps(write_own)},
          {"write_lines_other_core_read_gbps", gbps(write_read_by_them)},
          {"write_lines_other_core_read_ns_per_line", write_read_by_them / lines * 1e9},
          {"pool_piece_microseconds", o.piece_microseconds},
          {"pool_split_overhead_microseconds", pair_seconds * 1e6 - o.piece_microseconds},
          {"pool_second_piece_on_worker_share", static_cast<double>(on_worker) / runs}};
}

}  // namespace bcpo::bench
