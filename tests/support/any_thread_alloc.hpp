#pragma once
// Counts allocations made on any thread while alive (see any_thread_alloc.cpp, which must be
// compiled into the test binary). Under sanitizers nothing is counted: tests skip there.

// Allocation tests skip under sanitizers (their allocator is interposed by the sanitizer).
#ifdef DRIFT_SANITIZER_BUILD
#define DRIFT_SKIP_UNDER_SANITIZERS() GTEST_SKIP() << "allocation counting is off under sanitizers"
#else
#define DRIFT_SKIP_UNDER_SANITIZERS() (void)0
#endif

namespace drift::test {

// Guards the guard: allocates through new (a vector: 2 allocations) and malloc (1) inside a
// counter and returns what it counted (a working counter sees at least 3).
long countedSelfTestAllocations();

class AnyThreadAllocCounter {
 public:
  AnyThreadAllocCounter();
  ~AnyThreadAllocCounter();
  AnyThreadAllocCounter(const AnyThreadAllocCounter&) = delete;
  AnyThreadAllocCounter& operator=(const AnyThreadAllocCounter&) = delete;
  long count() const;
};

}  // namespace drift::test
