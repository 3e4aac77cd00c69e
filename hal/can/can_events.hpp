#pragma once
// CanEventRing: log events from the RT thread to the HAL's logger thread.
//
// The RT path may not format text or write to a file, so read()/write() push a small POD event
// (which motor/bus, what cause, two numbers) and the logger thread turns it into one log line
// naming the motor and the cause. Single producer (RT thread) / single consumer (logger thread);
// a full ring drops the event and the HAL counts it (CanHalCounters::log_dropped).

#include <cstddef>
#include <cstdint>

#include "base/spsc_ring.hpp"

namespace drift::hal {

enum class CanEventKind : uint8_t {
  kMotorFault = 0,   // motor, a = CanFaultCause, b = detail (elapsed us, code, state)
  kUnknownId,        // bus, a = CAN id, b = count so far
  kMalformed,        // bus, motor (or 0xFFFF), a = CAN id, b = count so far << 8 | length
  kBusState,         // bus, a = new comms::can::BusState, b = tx/rx error counters (tx<<8|rx)
  kBusRestarted,     // bus, a = motors re-enabled
  kMissedReplies,    // motor, a = count so far (powers of two only)
  kTxDropped,        // bus, a = count so far (powers of two only)
  kMotorRecovered,   // motor (after a bus restart)
  kUnknownMitId,     // bus, a = CAN (reply) id, b = payload motor id << 16 | count so far
  kIoError,          // bus, a = comms::can::IoStatus, b = 0 send / 1 receive (first one only)
  kTempWarning,      // motor, a = degC
  kQuickStopEnded,   // motor, a = 0 standstill / 1 timeout, b = elapsed us
  kRecovering,       // motor (re-running its bring-up)
  kRecovered,        // motor, a = its previous CanFaultCause
  kRecoveryRefused,  // motor, a = CanFaultCause (or 0xFF: timed out), b = detail
  kFaultCleared,     // the executor's reset cleared the HAL fault
};

struct CanEvent {
  int64_t t_ns = 0;
  CanEventKind kind = CanEventKind::kMotorFault;
  uint8_t bus = 0;
  uint16_t motor = 0xFFFF;  // joint index, 0xFFFF = none
  uint32_t a = 0;
  uint32_t b = 0;
};

// Single producer (RT thread) / single consumer (logger thread, or flushLog() under the HAL's
// log mutex). Capacity fixed at construction.
using CanEventRing = base::SpscRing<CanEvent>;
inline constexpr size_t kCanEventRingCapacity = 256;

// RT-safe: true for 1, 2, 4, 8, ... so repeated conditions log O(log n) lines.
inline bool isPowerOfTwo(uint64_t n) noexcept {
  return n != 0 && (n & (n - 1)) == 0;
}

}  // namespace drift::hal
