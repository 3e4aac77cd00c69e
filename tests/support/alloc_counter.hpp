#pragma once
// Counts heap allocations made by the calling thread while a guard is active. Linking
// drift_test_alloc replaces the global operator new/delete and malloc-family functions.
// Under sanitizers (which own the allocator) counting is unavailable: allocCountingAvailable()
// is false and tests skip.

#include <cstdint>

namespace drift::test {

bool allocCountingAvailable();

class AllocGuard {
 public:
  AllocGuard();
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  uint64_t count() const;
};

}  // namespace drift::test
