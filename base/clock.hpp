#pragma once
// The clocks of drift-rt. Every timestamp in shm, in logs and on the wire is one of these two:
// CLOCK_MONOTONIC (deadlines, ages, delays; never jumps) or CLOCK_REALTIME (wall-clock stamps
// for other hosts and for people). Both read the vDSO: no system call, RT-safe.

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace drift::base {

inline constexpr int64_t kNsPerSec = 1'000'000'000LL;

// RT-safe.
constexpr int64_t toNs(const timespec& ts) noexcept {
  return static_cast<int64_t>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}

// RT-safe. `ns` >= 0.
constexpr timespec toTimespec(int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerSec);
  ts.tv_nsec = static_cast<long>(ns % kNsPerSec);
  return ts;
}

// RT-safe. CLOCK_MONOTONIC in nanoseconds.
inline int64_t monotonicNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return toNs(ts);
}

// RT-safe. CLOCK_REALTIME in nanoseconds since the Unix epoch.
inline int64_t realtimeNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return toNs(ts);
}

// RT-safe. Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns` (an absolute deadline
// does not drift with the time spent between ticks). A signal does not shorten the sleep.
inline void sleepUntilMonotonicNs(int64_t deadline_ns) noexcept {
  const timespec ts = toTimespec(deadline_ns);
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace drift::base
