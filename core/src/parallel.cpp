#include "bcpo/parallel.hpp"

#include <chrono>
#include <string>

#include "bcpo/error.hpp"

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
  claim_.store(kFree, std::memory_order_release);  // publishes task_ and call_
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
}

std::exception_ptr WorkerPool::finish() {
  std::uint32_t expected = kFree;
  if (claim_.compare_exchange_strong(expected, kCaller, std::memory_order_acq_rel)) {
    // The worker has not started it: run it here (the same computation on another thread).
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
    try {
      call_(task_);
    } catch (...) {
      error_ = std::current_exception();
    }
    claim_.store(kDone, std::memory_order_release);
    claim_.notify_one();
  }
}

}  // namespace bcpo
