#include "bcpo/parallel.hpp"

#include <chrono>
#include <string>

#include "bcpo/error.hpp"
#include "bcpo/float_mode.hpp"

namespace bcpo {

namespace {
// How long a thread spins before it sleeps: the parallel pieces of one update come a few
// microseconds apart, a futex wake-up costs tens of them; a longer spin would take CPU time
// from a second run sharing the machine.
constexpr auto kSpin = std::chrono::microseconds(400);

// Returns once value != old: spins for kSpin, then sleeps.
void wait_for_change(const std::atomic<std::uint32_t>& value, std::uint32_t old) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (int i = 1;; ++i) {
    if (value.load(std::memory_order_acquire) != old)
      return;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();  // lets the other hyperthread run; elsewhere a plain spin
#endif
    if (i % 64 == 0 && std::chrono::steady_clock::now() > until)
      break;
  }
  while (value.load(std::memory_order_acquire) == old)
    value.wait(old, std::memory_order_acquire);
}
}  // namespace

namespace {
thread_local std::vector<float>* t_piece_scratch = nullptr;
}

std::vector<float>& piece_scratch() {
  if (t_piece_scratch != nullptr)
    return *t_piece_scratch;
  // Declared here, not above: a thread-local with a destructor registers it (and allocates) on
  // its thread's first pass, which must not happen inside a piece.
  thread_local std::vector<float> own;
  return own;
}

WorkerPool::ScratchScope::ScratchScope(std::vector<float>* buffer) : previous_(t_piece_scratch) {
  t_piece_scratch = buffer;
}

WorkerPool::ScratchScope::~ScratchScope() {
  t_piece_scratch = previous_;
}

int default_run_threads() {
  return std::thread::hardware_concurrency() >= 2 ? 2 : 1;
}

WorkerPool::WorkerPool(int threads) {
  if (threads < 1 || threads > kMaxRunThreads) {
    throw Error("threads must be 1 or 2 (the agents split their work in two), got " +
                std::to_string(threads));
  }
  if (threads == 2)
    worker_ = std::thread([this] { work(); });
}

WorkerPool::~WorkerPool() {
  if (!worker_.joinable())
    return;
  stop_.store(true, std::memory_order_relaxed);
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
  worker_.join();
}

namespace {
constexpr std::uint32_t kFree = 0, kWorker = 1, kCaller = 2, kDone = 3;
}

void WorkerPool::start(void* task, Trampoline call) {
  task_ = task;
  call_ = call;
  float_mode_ = float_mode();
  claim_.store(kFree, std::memory_order_release);  // publishes task_ and call_
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
}

std::exception_ptr WorkerPool::finish() {
  std::uint32_t expected = kFree;
  if (claim_.compare_exchange_strong(expected, kCaller, std::memory_order_acq_rel)) {
    // The worker has not started it: run it here (the same computation on another thread).
    const ScratchScope scope(&scratch_[1]);
    try {
      call_(task_);
    } catch (...) {
      return std::current_exception();
    }
    return nullptr;
  }
  if (expected == kWorker)
    wait_for_change(claim_, kWorker);
  return std::exchange(error_, nullptr);
}

void WorkerPool::work() {
  std::uint32_t seen = 0;
  for (;;) {
    wait_for_change(posted_, seen);
    seen = posted_.load(std::memory_order_acquire);
    if (stop_.load(std::memory_order_relaxed))
      return;
    std::uint32_t expected = kFree;
    if (!claim_.compare_exchange_strong(expected, kWorker, std::memory_order_acq_rel))
      continue;  // the caller ran it
    // The caller's mode: a piece gives the same bits on either thread.
    if (float_mode() != float_mode_)
      set_float_mode(float_mode_);
    try {
      const ScratchScope scope(&scratch_[1]);
      call_(task_);
    } catch (...) {
      error_ = std::current_exception();
    }
    claim_.store(kDone, std::memory_order_release);
    claim_.notify_one();
  }
}

}  // namespace bcpo
