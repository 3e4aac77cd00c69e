// The allocation guard itself: a guard that counts nothing would make every "allocates
// nothing" test pass vacuously.
#include "tests/support/alloc_guard.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <thread>

namespace drift::test {
namespace {

TEST(AllocGuard, BothScopesSeeNewAndMalloc) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  EXPECT_GE(countedSelfTestAllocations(AllocScope::kCallingThread), 3U);
  EXPECT_GE(countedSelfTestAllocations(AllocScope::kAnyThread), 3U);
}

void allocateOnce() {
  void* volatile p = std::malloc(32);  // volatile: keeps the allocation observable
  std::free(p);
}

TEST(AllocGuard, CallingThreadScopeIgnoresOtherThreadsAnyThreadScopeDoesNot) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  // The worker is started before the guards (starting a thread allocates on the caller) and
  // allocates once when released; releasing and joining it allocate nothing here.
  std::atomic<bool> go{false};  // seq_cst: a test flag, no ordering subtleties wanted
  std::thread worker([&] {
    while (!go.load())
      std::this_thread::yield();
    allocateOnce();
  });
  AllocGuard any(AllocScope::kAnyThread);
  AllocGuard mine(AllocScope::kCallingThread);
  go.store(true);
  worker.join();
  EXPECT_EQ(mine.count(), 0U);
  EXPECT_GE(any.count(), 1U);
}

TEST(AllocGuard, CountsRestartAtZeroAndStopWithTheGuard) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  {
    AllocGuard g;
    allocateOnce();
    EXPECT_EQ(g.count(), 1U);
  }
  AllocGuard g;
  EXPECT_EQ(g.count(), 0U);
}

}  // namespace
}  // namespace drift::test
