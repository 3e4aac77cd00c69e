#pragma once
// RobotHal: the contract between the executor and a robot (simulated, CAN motors, DDS robot).
//
// Lifecycle (non-RT, may allocate, block and throw nothing): configure() -> activate() ->
// [read()/write() every tick from the RT thread] -> deactivate().
// read() and write() are RT-safe: non-blocking, no allocation, no locks, no syscalls that
// can block; they return a small status instead of throwing.

#include <array>
#include <cstdint>
#include <string>

#include "base/result.hpp"
#include "config/config.hpp"
#include "hal/hal_counters.hpp"

namespace drift::hal {

using config::kMaxJoints;

enum class HalStatus : uint8_t {
  kOk = 0,
  kNoData,  // nothing new this tick (state keeps its previous values; not a fault by itself)
  kStale,   // state older than the HAL's timeout: the executor goes to its safe state
  kError,   // transient I/O error (counted)
  kFault,   // the robot side reports a fault: the executor latches its fault state
};

const char* toString(HalStatus s);

struct RobotState {
  uint32_t joints = 0;
  std::array<double, kMaxJoints> position{};
  std::array<double, kMaxJoints> velocity{};
  std::array<double, kMaxJoints> effort{};
  int64_t stamp_ns = 0;  // CLOCK_MONOTONIC time the HAL received / computed this state
};

enum class CommandMode : uint8_t {
  kPosition = 0,  // PD law around position/velocity with feed-forward effort
  kDamp,          // zero stiffness, damping only (kp ignored)
  kDisabled,      // motors limp / disabled
};

struct Command {
  uint32_t joints = 0;
  CommandMode mode = CommandMode::kPosition;
  std::array<double, kMaxJoints> position{};
  std::array<double, kMaxJoints> velocity{};  // feed-forward
  std::array<double, kMaxJoints> effort{};    // feed-forward
  std::array<double, kMaxJoints> kp{};
  std::array<double, kMaxJoints> kd{};
};

// A HAL's re-run of the bring-up of its faulted parts (driftctl reset), docs/safety.md.
enum class RecoveryStatus : uint8_t { kIdle = 0, kRunning, kDone, kRefused };

struct HalCapabilities {
  bool damp = false;  // supports CommandMode::kDamp
};

class RobotHal {
 public:
  virtual ~RobotHal() = default;
  RobotHal() = default;
  RobotHal(const RobotHal&) = delete;
  RobotHal& operator=(const RobotHal&) = delete;

  virtual std::string name() const = 0;
  virtual HalCapabilities capabilities() const = 0;

  // Non-RT lifecycle.
  virtual Result<void> configure() = 0;
  virtual Result<void> activate() = 0;
  virtual Result<void> deactivate() = 0;

  // RT-safe: called once per tick from the executor thread only.
  virtual HalStatus read(RobotState& state) noexcept = 0;
  // RT-safe: called once per tick from the executor thread only, after read().
  virtual HalStatus write(const Command& cmd) noexcept = 0;

  // Fault recovery (driftctl reset). requestRecovery() (owner thread, while read()/write() run)
  // asks the HAL to re-run the bring-up of what faulted; false = it has no latched fault of its
  // own (nothing to recover). The RT path then does it tick by tick; recoveryStatus() (owner
  // thread) reports kRunning, then kDone or kRefused with the reason. The executor's reset calls
  // clearFaultFromRT() (RT-safe), which clears a latched fault once its recovery is done.
  virtual bool requestRecovery() { return false; }
  virtual RecoveryStatus recoveryStatus(std::string* reason) {
    (void)reason;
    return RecoveryStatus::kIdle;
  }
  virtual void clearFaultFromRT() noexcept {}

  // Non-RT, once after configure(): lists every counter of the HAL (hal_counters.hpp) for the
  // shm telemetry block. Adding a counter is one out.add() line; the default lists none.
  virtual void describeCounters(HalCounterList& out) const { (void)out; }
};

}  // namespace drift::hal
