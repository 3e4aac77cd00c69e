#pragma once
// Counts allocations made on any thread while alive (see any_thread_alloc.cpp, which must be
// compiled into the test binary). Under sanitizers nothing is counted: tests skip there.

namespace drift::test {

class AnyThreadAllocCounter {
 public:
  AnyThreadAllocCounter();
  ~AnyThreadAllocCounter();
  AnyThreadAllocCounter(const AnyThreadAllocCounter&) = delete;
  AnyThreadAllocCounter& operator=(const AnyThreadAllocCounter&) = delete;
  long count() const;
};

}  // namespace drift::test
