#include "policy/head/thread_pool.hpp"

#include <sched.h>

#include <cstring>
#include <string>

namespace drift::policy {

namespace {
constexpr std::size_t kWorkerStack = 16u * 1024u * 1024u;
// Ops come back-to-back during a forward pass; a short spin avoids a futex round trip per
// op, then the thread sleeps so that an idle head costs no CPU.
constexpr int kSpinIterations = 20000;

inline void cpuRelax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
}  // namespace

Result<std::unique_ptr<ThreadPool>> ThreadPool::create(int threads, const std::vector<int>& cpus) {
  if (threads < 1 || threads > 256) {
    return makeError("head threads must be in [1, 256], got " + std::to_string(threads));
  }
  for (int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE) {
      return makeError("head cpu " + std::to_string(cpu) + " is out of range");
    }
  }
  std::unique_ptr<ThreadPool> pool(new ThreadPool());
  pool->args_.resize(static_cast<std::size_t>(threads));
  pool->threads_.reserve(static_cast<std::size_t>(threads));
  for (int i = 0; i < threads; ++i) {
    pool->args_[static_cast<std::size_t>(i)] = WorkerArg{pool.get(), i};
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setstacksize(&attr, kWorkerStack);
    if (!cpus.empty()) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpus[static_cast<std::size_t>(i) % cpus.size()], &set);
      pthread_attr_setaffinity_np(&attr, sizeof(set), &set);
    }
    pthread_t th{};
    const int rc = pthread_create(&th, &attr, &ThreadPool::threadMain,
                                  &pool->args_[static_cast<std::size_t>(i)]);
    pthread_attr_destroy(&attr);
    if (rc != 0) {
      // The destructor joins the workers already started.
      std::string cpu =
          cpus.empty() ? std::string("unpinned")
                       : "cpu " + std::to_string(cpus[static_cast<std::size_t>(i) % cpus.size()]);
      return makeError("cannot start head worker " + std::to_string(i) + " (" + cpu +
                       "): " + std::strerror(rc));
    }
    pool->threads_.push_back(th);
  }
  return pool;
}

ThreadPool::~ThreadPool() {
  stop_.store(true, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  for (pthread_t t : threads_)
    pthread_join(t, nullptr);
}

void* ThreadPool::threadMain(void* arg) {
  auto* a = static_cast<WorkerArg*>(arg);
  a->pool->workerLoop(a->index);
  return nullptr;
}

void ThreadPool::workerLoop(int index) noexcept {
  std::uint32_t seen = 0;
  for (;;) {
    std::uint32_t g = generation_.load(std::memory_order_acquire);
    for (int spin = 0; g == seen && spin < kSpinIterations; ++spin) {
      cpuRelax();
      g = generation_.load(std::memory_order_acquire);
    }
    while (g == seen) {
      generation_.wait(seen, std::memory_order_acquire);
      g = generation_.load(std::memory_order_acquire);
    }
    seen = g;
    if (stop_.load(std::memory_order_acquire)) return;
    task_(ctx_, index, size());
    if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      done_.store(g, std::memory_order_release);
      done_.notify_one();
    }
  }
}

void ThreadPool::barrier() noexcept {  // allocation-free
  const std::uint32_t phase = barrier_phase_.load(std::memory_order_acquire);
  if (barrier_arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == size()) {
    // Reset before the release below: a worker that sees the new phase and arrives at the
    // next barrier must find the count at zero.
    barrier_arrived_.store(0, std::memory_order_relaxed);
    // seq_cst, paired with a sleeper's increment and re-check below: either this load sees
    // the sleeper, or the sleeper's re-check sees the new phase. Skipping the notify when
    // nobody sleeps matters: libstdc++ hashes every 64-byte-aligned atomic to one waiter
    // bucket, so the caller sleeping on done_ made each notify a futex syscall (5-20 us on
    // this kind of VM) on the barrier's critical path.
    barrier_phase_.fetch_add(1, std::memory_order_seq_cst);
    if (barrier_sleepers_.load(std::memory_order_seq_cst) > 0) barrier_phase_.notify_all();
    return;
  }
  std::uint32_t p = barrier_phase_.load(std::memory_order_acquire);
  for (int spin = 0; p == phase && spin < kSpinIterations; ++spin) {
    cpuRelax();
    p = barrier_phase_.load(std::memory_order_acquire);
  }
  if (p != phase) return;
  barrier_sleepers_.fetch_add(1, std::memory_order_seq_cst);
  p = barrier_phase_.load(std::memory_order_seq_cst);
  while (p == phase) {
    barrier_phase_.wait(phase, std::memory_order_acquire);
    p = barrier_phase_.load(std::memory_order_acquire);
  }
  // relaxed: only a count; the phase above carried the synchronisation.
  barrier_sleepers_.fetch_sub(1, std::memory_order_relaxed);
}

void ThreadPool::run(Task task, void* ctx) noexcept {  // allocation-free
  task_ = task;
  ctx_ = ctx;
  remaining_.store(size(), std::memory_order_relaxed);
  const std::uint32_t g = generation_.fetch_add(1, std::memory_order_release) + 1;
  generation_.notify_all();
  // The caller sleeps instead of spinning: with as many workers as cores, a spinning
  // caller would steal a core from a worker and double the time of every op.
  std::uint32_t d = done_.load(std::memory_order_acquire);
  while (d != g) {
    done_.wait(d, std::memory_order_acquire);
    d = done_.load(std::memory_order_acquire);
  }
}

}  // namespace drift::policy
