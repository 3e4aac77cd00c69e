#pragma once
// DdsEvent: what the DDS HAL's receive path and RT path tell its logger thread. They never
// format or write text themselves; per-sample events are pushed only at the 1st, 2nd, 4th,
// 8th ... occurrence (the line names the total and how many were suppressed since the last).

#include <cstdint>

#include "base/spsc_ring.hpp"

namespace drift::hal {

enum class DdsEventKind : uint8_t {
  kNonFinite,    // non-finite value in a used state interface (joint, iface, value)
  kPosition,     // position outside the limits by more than the margin (joint, value, bound)
  kVelocity,     // |velocity| above velocity_factor * velocity_limit (joint, value, bound)
  kJump,         // position step the velocity bound cannot explain (joint, value, bound)
  kExtraJoints,  // the state message names joints the robot does not have (count)
  kStale,        // no fresh state within state_timeout (value = age in s)
  kRecovery,     // fresh state again after stale (count)
  kRestart,      // state from a new writer: a restarted robot (count)
  kWithheld,     // a command farther than command_bound from the measured position (joint, ...)
  kDropped,      // a malformed sample dropped (iface = the Verdict: bad CRC, header, size, names)
};

enum class DdsInterface : uint8_t { kPosition, kVelocity, kEffort };
const char* toString(DdsInterface i);

struct DdsEvent {
  DdsEventKind kind = DdsEventKind::kNonFinite;
  uint8_t iface = 0;  // DdsInterface
  uint32_t joint = 0;
  double value = 0.0;
  double bound = 0.0;
  uint64_t count = 0;       // occurrences so far
  uint64_t suppressed = 0;  // occurrences not logged since the previous line
};

using DdsEventRing = base::SpscRing<DdsEvent>;

// 1, 2, 4, 8, ...: whether the n-th occurrence of a per-sample message gets a line.
constexpr bool logOccurrence(uint64_t n) noexcept {
  return n != 0 && (n & (n - 1)) == 0;
}

}  // namespace drift::hal
