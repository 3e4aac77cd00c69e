#pragma once
// A fixed pool of intra-op worker threads for the head, each pinned to one configured CPU.
//
// Why our own pool rather than Eigen's OpenMP: the threads must be pinned to the inference
// CPUs (never the RT executor's), created once at load (no allocation or thread creation
// on the hot path), and split work statically so that results do not depend on timing.
// Each parallel op calls `run(fn, ctx)`: every worker executes fn(ctx, index, count) once.
// A task may call barrier() to wait for the other workers inside one run(): a pass with many
// dependent steps then costs one dispatch (two futex round trips through the caller) instead
// of one per step.
//
// Thread contract: run() is called by one thread at a time (the inference thread).

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include <pthread.h>

#include "base/result.hpp"

namespace drift::policy {

class ThreadPool {
 public:
  using Task = void (*)(void* ctx, int index, int count) noexcept;

  // threads >= 1; worker i is pinned to cpus[i % cpus.size()] (no pinning if cpus is empty).
  // Worker stacks are 16 MiB because Eigen's GEMM packs its blocks on the stack.
  static Result<std::unique_ptr<ThreadPool>> create(int threads, const std::vector<int>& cpus);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(threads_.size()); }

  // Runs task on every worker and returns when all have finished. Allocation-free, noexcept.
  void run(Task task, void* ctx) noexcept;

  // Called by every worker of the running task the same number of times: returns once all
  // of them have called it (their writes before it are visible after it). Spins briefly,
  // then sleeps. Allocation-free, RT-safe in the sense of the workers (no syscall unless
  // a worker is late).
  void barrier() noexcept;

  // Convenience: f(index, count) on every worker; f lives on the caller's stack.
  template <typename F>
  void forEach(F& f) noexcept {  // allocation-free
    run([](void* c, int i, int n) noexcept { (*static_cast<F*>(c))(i, n); }, &f);
  }

 private:
  ThreadPool() = default;
  static void* threadMain(void* arg);
  void workerLoop(int index) noexcept;

  struct WorkerArg {
    ThreadPool* pool;
    int index;
  };

  std::vector<pthread_t> threads_;
  std::vector<WorkerArg> args_;
  Task task_ = nullptr;  // written by run() before the release increment of generation_
  void* ctx_ = nullptr;
  // Bumped (release) by run() to start a job; workers acquire it, then read task_/ctx_.
  alignas(64) std::atomic<std::uint32_t> generation_{0};
  // Counts workers still busy; the last one (acq_rel) publishes done_ for run().
  alignas(64) std::atomic<int> remaining_{0};
  // Set (release) to the finished generation; run() acquires it so workers' writes are seen.
  alignas(64) std::atomic<std::uint32_t> done_{0};
  // barrier(): arrivals in the current phase (acq_rel, so the last arrival sees every
  // worker's writes), and the phase, bumped (release) by the last arrival after it reset
  // the count; waiters acquire it.
  alignas(64) std::atomic<int> barrier_arrived_{0};
  alignas(64) std::atomic<std::uint32_t> barrier_phase_{0};
  // Workers asleep in barrier() (seq_cst with the phase bump, see barrier()); the last
  // arrival notifies only when it is non-zero.
  alignas(64) std::atomic<int> barrier_sleepers_{0};
  // Set once by the destructor (release) and read after a generation change (acquire).
  std::atomic<bool> stop_{false};
};

}  // namespace drift::policy
