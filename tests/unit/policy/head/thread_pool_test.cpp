// The head's worker pool: every worker runs each task once, workers are pinned to the
// configured CPUs, and bad configurations are rejected with a message.
#include <gtest/gtest.h>
#include <sched.h>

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
