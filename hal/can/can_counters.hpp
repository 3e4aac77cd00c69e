#pragma once
// CanHalCounters: what the CAN HAL exposes for telemetry (driftctl, the status line).
//
// Thread contract: every field is written only by the executor (RT) thread inside
// CanHal::read()/write() (bring-up writes happen before activate() returns; from then until the
// first write() the keep-alive thread writes the bus tx counters and keepalive_frames, handed
// over to the RT thread by an acquire/release token, can_hal_keepalive.cpp); any thread may read
// them at any time. Each field is an independent count or state code, so every access is
// memory_order_relaxed: nothing else is published through these values, and a reader may see
// one counter a tick ahead of another. The struct lives inside the CanHal object; its address
// is stable for the HAL's lifetime.

#include <array>
#include <atomic>
#include <cstdint>

#include "config/config.hpp"
#include "hal/can/can_hal_config.hpp"

namespace drift::hal {

enum class CanFaultCause : uint8_t {
  kNone = 0,
  kReplyTimeout,      // no reply within reply_timeout_ms
  kMalformedReply,    // reply from this motor with a wrong length / layout
  kMotorError,        // the motor reported an error code (value = code)
  kBusOff,            // its bus went bus-off
  kErrorPassive,      // its bus went error-passive (hal.can.error_passive: fault)
  kNonFiniteCommand,  // the command for it was NaN/Inf: never sent, safe state instead
  kDriveFault,        // CiA 402 statusword reports Fault / fault reaction
  kEmcy,              // CiA 402 emergency message (value = error code)
  kHeartbeatTimeout,  // CiA 402 heartbeat missing
  kNmtState,          // CiA 402 node left operational (value = NMT state)
  kOverTemperature,   // MIT reply temperature at or above the model's temp_fault_c (value = degC)
  kMotorDisabled,     // Damiao reply status "disabled" while the motor should be enabled
  // Implausible feedback (value = the joint-side value as float bits): docs/safety.md.
  kFeedbackPosition,   // position outside the joint limits by more than feedback.position_margin
  kFeedbackVelocity,   // |velocity| above feedback.velocity_factor * velocity_max
  kFeedbackJump,       // position step that velocity limit * elapsed time + margin cannot explain
  kFeedbackNonFinite,  // NaN/Inf position or velocity
  kStuckEncoder,       // position replies unchanged while the command moved (stuck_encoder)
};
const char* toString(CanFaultCause c);

struct CanBusCounters {
  std::atomic<uint64_t> tx{0};             // frames written
  std::atomic<uint64_t> tx_dropped{0};     // ENOBUFS/EAGAIN: TX queue full, dropped (not retried)
  std::atomic<uint64_t> tx_errors{0};      // other write errors (interface down, bus-off)
  std::atomic<uint64_t> rx{0};             // frames read (data frames)
  std::atomic<uint64_t> rx_unknown{0};     // frames no configured motor claims (wrong ids)
  std::atomic<uint64_t> rx_malformed{0};   // frames with a known id but a wrong layout
  std::atomic<uint64_t> rx_errors{0};      // read errors
  std::atomic<uint64_t> error_frames{0};   // CAN error frames
  std::atomic<uint64_t> warnings{0};       // error-warning reports
  std::atomic<uint64_t> error_passive{0};  // error-passive reports
  std::atomic<uint64_t> bus_off{0};        // bus-off events
  std::atomic<uint64_t> restarts{0};       // controller restarted after bus-off
  std::atomic<uint8_t> state{0};           // comms::can::BusState
};

struct CanMotorCounters {
  std::atomic<uint64_t> commands{0};        // command frames sent
  std::atomic<uint64_t> replies{0};         // valid replies / TPDO1 received
  std::atomic<uint64_t> missed_replies{0};  // ticks that ended without a reply (late or lost)
  std::atomic<uint64_t> timeouts{0};        // reply timeouts (each one is a fault)
  std::atomic<uint64_t> malformed{0};       // malformed replies
  std::atomic<uint64_t> saturated{0};       // commands clamped to joint limits or model ranges
  std::atomic<uint64_t> nonfinite{0};       // non-finite commands refused
  std::atomic<uint64_t> faults{0};          // faults latched for this motor
  std::atomic<uint64_t> emcy{0};            // CiA 402 emergency messages
  std::atomic<uint64_t> implausible{0};     // replies refused by the feedback plausibility check
  std::atomic<uint64_t> step_clamped{0};    // stiff commands pulled to max_position_step
  std::atomic<uint64_t> temp_warnings{0};   // crossings of the model's temp_warn_c
  std::atomic<uint64_t> quick_stops{0};     // CiA 402 quick stops held (fault reaction / stop)
  std::atomic<uint64_t> quick_stop_timeouts{0};  // ... that ended by quick_stop.timeout_ms
  std::atomic<uint64_t> recoveries{0};           // re-run bring-ups that succeeded (driftctl reset)
  std::atomic<uint8_t> fault_cause{0};           // CanFaultCause of the latched fault (0 = none)
  std::atomic<uint8_t> error_code{0};            // last vendor error code (MIT) / 0
  std::atomic<uint8_t> drive_state{0};           // CiA 402 DriveState
  std::atomic<int16_t> temperature{0};           // degC, MIT cubemars8/damiao8 formats
};

struct CanHalCounters {
  std::atomic<uint64_t> ticks{0};             // write() calls
  std::atomic<uint64_t> faults{0};            // motor faults latched (sum over motors)
  std::atomic<bool> fault_latched{false};     // read() reports kFault while set
  std::atomic<uint64_t> log_dropped{0};       // log events the event ring had no room for
  std::atomic<uint64_t> recoveries{0};        // recoveries (driftctl reset) that cleared the fault
  std::atomic<uint64_t> recovery_refused{0};  // recoveries refused (the cause persisted)
  // Zero-stiffness frames the keep-alive thread sent between bring-up and the first write()
  // (its only writer; it stops before the RT thread's first frame, see can_hal_keepalive.cpp).
  std::atomic<uint64_t> keepalive_frames{0};
  uint32_t bus_count = 0;  // set at configure, constant afterwards
  uint32_t motor_count = 0;
  std::array<CanBusCounters, kMaxCanBuses> buses{};
  std::array<CanMotorCounters, config::kMaxJoints> motors{};  // index = joint index
};

// Single-writer increment (RT thread only, see the contract above).
inline void bumpCounter(std::atomic<uint64_t>& c, uint64_t n = 1) noexcept {
  c.store(c.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
}

}  // namespace drift::hal
