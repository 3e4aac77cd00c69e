#pragma once
// CanEventRing: log events from the RT thread to the HAL's logger thread.
//
// The RT path may not format text or write to a file, so read()/write() push a small POD event
// (which motor/bus, what cause, two numbers) and the logger thread turns it into one log line
// naming the motor and the cause. Single producer (RT thread) / single consumer (logger thread);
// a full ring drops the event and the HAL counts it (CanHalCounters::log_dropped).

#include <array>
#include <atomic>
#include <cstdint>

namespace drift::hal {

enum class CanEventKind : uint8_t {
  kMotorFault = 0,  // motor, a = CanFaultCause, b = detail (elapsed us, code, state)
  kUnknownId,       // bus, a = CAN id, b = count so far
  kMalformed,       // bus, motor (or 0xFFFF), a = CAN id, b = length
  kBusState,        // bus, a = new comms::can::BusState, b = tx/rx error counters (tx<<8|rx)
  kBusRestarted,    // bus, a = motors re-enabled
  kMissedReplies,   // motor, a = count so far (powers of two only)
  kTxDropped,       // bus, a = count so far (powers of two only)
  kMotorRecovered,  // motor (after a bus restart)
};

struct CanEvent {
  int64_t t_ns = 0;
  CanEventKind kind = CanEventKind::kMotorFault;
  uint8_t bus = 0;
  uint16_t motor = 0xFFFF;  // joint index, 0xFFFF = none
  uint32_t a = 0;
  uint32_t b = 0;
};

template <size_t N>
class SpscEventRing {
  static_assert((N & (N - 1)) == 0, "N must be a power of two");

 public:
  // RT-safe (producer only).
  bool push(const CanEvent& e) noexcept {
    const uint64_t h = head_.load(std::memory_order_relaxed);  // relaxed: own index
    // acquire: pairs with the consumer's release of tail_; the slot is free to overwrite.
    if (h - tail_.load(std::memory_order_acquire) >= N) return false;
    slots_[h & (N - 1)] = e;
    // release: publishes the slot to the consumer's acquire load of head_.
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  // Consumer only.
  bool pop(CanEvent& e) noexcept {
    const uint64_t t = tail_.load(std::memory_order_relaxed);  // relaxed: own index
    // acquire: pairs with the producer's release of head_; the slot contents are visible.
    if (t == head_.load(std::memory_order_acquire)) return false;
    e = slots_[t & (N - 1)];
    // release: hands the slot back to the producer (pairs with its acquire of tail_).
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }

 private:
  std::array<CanEvent, N> slots_{};
  alignas(64) std::atomic<uint64_t> head_{0};
  alignas(64) std::atomic<uint64_t> tail_{0};
};

// RT-safe: true for 1, 2, 4, 8, ... so repeated conditions log O(log n) lines.
inline bool isPowerOfTwo(uint64_t n) noexcept {
  return n != 0 && (n & (n - 1)) == 0;
}

}  // namespace drift::hal
