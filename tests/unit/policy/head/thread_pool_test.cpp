// The head's worker pool: every worker runs each task once, workers are pinned to the
// configured CPUs, and bad configurations are rejected with a message.
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <vector>

#include "policy/head/thread_pool.hpp"

namespace drift::policy {
namespace {

TEST(HeadThreadPool, RunsEveryWorkerOncePerTask) {
  auto pool = ThreadPool::create(3, {});
  ASSERT_TRUE(pool.ok()) << pool.error();
  std::vector<std::atomic<int>> hits(3);
  for (int round = 0; round < 200; ++round) {
    auto f = [&](int i, int n) noexcept {
      if (n == 3) hits[static_cast<std::size_t>(i)].fetch_add(1);
    };
    (*pool)->forEach(f);
  }
  for (auto& h : hits)
    EXPECT_EQ(h.load(), 200);
}

TEST(HeadThreadPool, BarrierSeparatesThePhasesOfOneTask) {
  // Each worker writes its slot of phase p, waits at the barrier, then reads every slot of
  // phase p: with a broken barrier some worker reads a slot not yet written (plain ints, so
  // ThreadSanitizer reports the race too). Workers sleep at random points so that the
  // futex side of the barrier is exercised as well as the spin.
  constexpr int kWorkers = 3, kPhases = 300;
  auto pool = ThreadPool::create(kWorkers, {});
  ASSERT_TRUE(pool.ok()) << pool.error();
  std::vector<int> slots(static_cast<std::size_t>(kWorkers * kPhases), -1);
  std::vector<int> bad(kWorkers, 0);
  auto f = [&](int i, int n) noexcept {
    for (int p = 0; p < kPhases; ++p) {
      if ((p * 7 + i) % 50 == 0) usleep(2000);
      slots[static_cast<std::size_t>(p * n + i)] = p;
      (*pool)->barrier();
      for (int j = 0; j < n; ++j) {
        if (slots[static_cast<std::size_t>(p * n + j)] != p) ++bad[static_cast<std::size_t>(i)];
      }
    }
  };
  (*pool)->forEach(f);
  (*pool)->forEach(f);  // the barrier's state carries over from one task to the next
  for (int i = 0; i < kWorkers; ++i)
    EXPECT_EQ(bad[static_cast<std::size_t>(i)], 0) << "worker " << i;
}

TEST(HeadThreadPool, WorkersArePinnedToConfiguredCpus) {
  cpu_set_t allowed;
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  int cpu = -1;
  for (int c = CPU_SETSIZE - 1; c >= 0; --c) {
    if (CPU_ISSET(c, &allowed)) cpu = c;  // lowest CPU this process may use
  }
  ASSERT_GE(cpu, 0);
  auto pool = ThreadPool::create(2, {cpu});
  ASSERT_TRUE(pool.ok()) << pool.error();
  std::vector<int> count(2, -1), on_cpu(2, -1);
  auto f = [&](int i, int) noexcept {
    cpu_set_t set;
    sched_getaffinity(0, sizeof(set), &set);
    count[static_cast<std::size_t>(i)] = CPU_COUNT(&set);
    on_cpu[static_cast<std::size_t>(i)] = sched_getcpu();
  };
  (*pool)->forEach(f);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(count[static_cast<std::size_t>(i)], 1) << "worker " << i;
    EXPECT_EQ(on_cpu[static_cast<std::size_t>(i)], cpu) << "worker " << i;
  }
}

TEST(HeadThreadPool, RejectsBadConfiguration) {
  auto zero = ThreadPool::create(0, {});
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().find("threads"), std::string::npos);
  auto bad_cpu = ThreadPool::create(1, {-3});
  ASSERT_FALSE(bad_cpu.ok());
  EXPECT_NE(bad_cpu.error().find("cpu -3"), std::string::npos);
}

}  // namespace
}  // namespace drift::policy
