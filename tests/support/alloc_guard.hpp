#pragma once
// Counts heap allocations while a guard is alive, for the "this path allocates nothing"
// tests. Linking drift_test_alloc replaces the global operator new/delete and interposes the
// malloc family (Eigen and C libraries allocate with malloc, not new).
//
// Two scopes:
// - kCallingThread: only the guarding thread's allocations (the executor tick, a HAL's RT
//   path: other threads of the test may allocate meanwhile);
// - kAnyThread: every thread's (code that runs on worker threads: the head's and the
//   encoder's intra-op pools). One any-thread guard at a time.
// Under sanitizers (which own the allocator) nothing is counted: allocCountingAvailable()
// is false and the tests skip (DRIFT_SKIP_UNDER_SANITIZERS).

#include <cstdint>

namespace drift::test {

bool allocCountingAvailable();

enum class AllocScope { kCallingThread, kAnyThread };

class AllocGuard {
 public:
  explicit AllocGuard(AllocScope scope = AllocScope::kCallingThread);
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  std::uint64_t count() const;

 private:
  AllocScope scope_;
};

// Guards the guard: allocates through new (a vector: 2 allocations) and malloc (1) inside a
// guard of `scope` and returns what it counted (a working counter sees at least 3).
std::uint64_t countedSelfTestAllocations(AllocScope scope);

}  // namespace drift::test

#define DRIFT_SKIP_UNDER_SANITIZERS()                                                  \
  do {                                                                                 \
    if (!::drift::test::allocCountingAvailable())                                      \
      GTEST_SKIP() << "allocation counting is off under sanitizers (they own malloc)"; \
  } while (0)
