#pragma once
// Clock: the time source of the CAN HAL and the simulated motors. Production uses
// CLOCK_MONOTONIC; tests drive a ManualClock so that timeouts and watchdogs are deterministic
// and independent of how fast the (noisy, shared) test machine runs.

#include <atomic>
#include <cstdint>

#include "base/clock.hpp"

namespace drift::comms::can {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t nowNs() const noexcept = 0;  // RT-safe
};

class MonotonicClock final : public Clock {
 public:
  int64_t nowNs() const noexcept override {  // RT-safe (vDSO)
    return base::monotonicNs();
  }
};

// Thread contract: set()/advance() by the test driver; nowNs() from any thread.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start_ns = 1'000'000'000LL) : now_(start_ns) {}
  // relaxed: the time value is the only data exchanged; tests that share it across threads
  // synchronise through the bus sockets, which order the accesses.
  int64_t nowNs() const noexcept override { return now_.load(std::memory_order_relaxed); }
  void set(int64_t ns) noexcept { now_.store(ns, std::memory_order_relaxed); }
  void advance(int64_t dns) noexcept { now_.fetch_add(dns, std::memory_order_relaxed); }

 private:
  std::atomic<int64_t> now_;
};

const Clock& monotonicClock();

}  // namespace drift::comms::can
