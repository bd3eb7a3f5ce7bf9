#pragma once
// A persistent worker for running two independent pieces of work at once (SAC's and TD3's twin
// critics, their Adam steps, Polyak updates). Results never depend on the thread count: the two
// pieces must write disjoint data and are the same computations whether they run side by side
// (threads = 2) or one after the other (threads = 1), so every number is bit-identical.
//
// The worker is created once; a call allocates nothing. Between calls it spins briefly (the
// pieces of one update come microseconds apart) and then sleeps on a futex, so an idle pool
// costs no CPU time that a second run on the machine could use. When the worker has not started
// the second piece by the time the caller is done with the first (its core is busy), the
// caller runs it itself. The second piece runs in the caller's floating-point mode
// (bcpo/float_mode.hpp: flushing subnormals or not) on either thread.
#include <atomic>
#include <cstdint>
#include <exception>
#include <memory>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "bcpo/export.hpp"

namespace bcpo {

// The most threads one run uses: every split in the agents is in two.
inline constexpr int kMaxRunThreads = 2;

// train.threads' default: 2 where the machine has two cores, else 1.
BCPO_API int default_run_threads();

// Scratch memory of the code running on this thread (the GEMM kernel's packing buffer), grown
// as needed and kept. Inside WorkerPool::run each of the two pieces has a buffer of its own,
// whichever thread runs it: a piece the caller takes over from a busy worker then finds the
// buffer it warmed up, and allocates nothing. Outside a run, a buffer per thread.
BCPO_API std::vector<float>& piece_scratch();

class BCPO_API WorkerPool {
 public:
  // threads: 1 (everything on the caller) or 2 (one worker); throws bcpo::Error otherwise.
  explicit WorkerPool(int threads = 1);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return worker_.joinable() ? 2 : 1; }

  // Runs first() on the calling thread and second() on the worker (or on the calling thread
  // after first(), when the worker has not started it by then), and returns when both are done;
  // with one thread, or when called from inside first() or second() (a nested call), first()
  // then second(). An exception from either is rethrown here (first()'s when both
  // throw) once both have stopped.
  template <typename First, typename Second>
  void run(First&& first, Second&& second) {
    if (!worker_.joinable() || running_) {
      first();
      second();
      return;
    }
    running_ = true;
    using S = std::remove_reference_t<Second>;
    start(const_cast<void*>(static_cast<const void*>(std::addressof(second))),
          [](void* task) { (*static_cast<S*>(task))(); });
    std::exception_ptr first_error;
    {
      const ScratchScope scope(&scratch_[0]);
      try {
        first();
      } catch (...) {
        first_error = std::current_exception();
      }
    }
    std::exception_ptr second_error = finish();
    running_ = false;
    if (first_error)
      std::rethrow_exception(first_error);
    if (second_error)
      std::rethrow_exception(second_error);
  }

 private:
  // Points piece_scratch() at `buffer` on this thread for the scope's life.
  class BCPO_API ScratchScope {
   public:
    explicit ScratchScope(std::vector<float>* buffer);
    ~ScratchScope();
    ScratchScope(const ScratchScope&) = delete;
    ScratchScope& operator=(const ScratchScope&) = delete;

   private:
    std::vector<float>* previous_;
  };

  using Trampoline = void (*)(void*);
  void start(void* task, Trampoline call);
  std::exception_ptr finish();
  void work();

  void* task_ = nullptr;
  Trampoline call_ = nullptr;
  std::uint32_t float_mode_ = 0;  // the caller's, for the worker to run the task in
  std::exception_ptr error_;
  // Set by the caller for the span of a parallel run (the worker sees it through posted_).
  bool running_ = false;
  // Bumped for each posted task: what wakes the worker.
  alignas(64) std::atomic<std::uint32_t> posted_{0};
  // Who runs the posted task: kFree until the worker (kWorker, then kDone) or the caller
  // (kCaller, when the worker has not started it by the time first() is done: a worker without
  // a core of its own never holds the caller up for long) claims it.
  alignas(64) std::atomic<std::uint32_t> claim_{0};
  std::atomic<bool> stop_{false};
  std::vector<float> scratch_[2];  // the first piece's and the second's (piece_scratch())
  std::thread worker_;
};

}  // namespace bcpo
