#pragma once
// A bare futex on a 32-bit atomic, for wake-ups on latency-critical paths. std::atomic::wait()
// (libstdc++ 12) spins and calls sched_yield() four times before it sleeps: on a CPU shared
// with other SCHED_FIFO threads of the same priority every one of those yields is a context
// switch, in the middle of the path it was meant to wait on. These sleep at once.
//
// The caller pairs them with its own "is anybody waiting" flag so that the waker can skip the
// system call (see DdsHal's tx_wake_ and echo_word_).

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <ctime>

namespace drift::base {

static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t), "a futex word is 32 bits");

// Sleeps while `word` holds `expected`, at most `timeout` (relative; nullptr = no limit). Returns
// on a wake-up, a changed word, a signal or the timeout: callers re-check their condition.
inline void futexWait(std::atomic<uint32_t>& word, uint32_t expected,
                      const timespec* timeout = nullptr) noexcept {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAIT_PRIVATE, expected, timeout,
          nullptr, 0);
}

// RT-safe: FUTEX_WAKE never blocks. Wakes up to `n` threads sleeping on `word`.
inline void futexWake(std::atomic<uint32_t>& word, int n) noexcept {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAKE_PRIVATE, n, nullptr, nullptr,
          0);
}

}  // namespace drift::base
