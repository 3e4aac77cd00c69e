#pragma once
// SimRobot: an N-joint robot with second-order joint dynamics under the commanded PD law.
//
// Each joint: J*qdd = tau - b*qd - fc*sign(qd), tau = sat(kp*(q* - q) + kd*(qd* - qd) + tau_ff).
// Position limits are hard stops. Optional Gaussian sensor noise and a command latency in
// ticks. Time advances by one motor period per write(): the simulation is deterministic for a
// given seed and command sequence, independent of wall-clock timing.
//
// Thread contract: configure/activate/deactivate from the owner thread; read/write from the RT
// thread only; the inspection functions (trueState, ...) only when the executor is stopped.

#include <atomic>
#include <random>
#include <vector>

#include "hal/robot_hal.hpp"

namespace drift::hal {

class SimRobot final : public RobotHal {
 public:
  SimRobot(const config::RobotConfig& robot, const config::SimConfig& sim, double motor_hz);

  std::string name() const override { return "sim"; }
  HalCapabilities capabilities() const override { return {.damp = true}; }

  Result<void> configure() override;
  Result<void> activate() override;
  Result<void> deactivate() override;

  HalStatus read(RobotState& state) noexcept override;    // RT-safe
  HalStatus write(const Command& cmd) noexcept override;  // RT-safe

  // Inspection for tests and the evaluation tool (executor stopped, or same thread).
  const RobotState& trueState() const { return truth_; }
  const Command& appliedCommand() const { return applied_; }
  uint64_t ticks() const { return ticks_; }
  // Fault injection for tests: read() reports kFault while set.
  void setFault(bool on) { fault_ = on; }
  // Resets joints to a pose (non-RT).
  void resetPose(const std::vector<double>& q);
  // "sim.<field>" (hal_counters.hpp).
  void describeCounters(HalCounterList& out) const override;

 private:
  void integrate(double dt) noexcept;

  config::RobotConfig robot_;
  config::SimConfig sim_;
  double dt_;
  uint32_t n_;
  RobotState truth_{};
  Command applied_{};
  std::vector<Command> latency_ring_;  // sized at configure
  uint64_t ticks_ = 0;
  bool active_ = false;
  bool fault_ = false;
  // Telemetry: written by the RT thread only (single writer), read by any thread; relaxed, each
  // is an independent count.
  struct Counters {
    std::atomic<uint64_t> reads{0};
    std::atomic<uint64_t> writes{0};
    std::atomic<uint64_t> write_errors{0};  // writes refused (inactive, wrong joint count)
    std::atomic<uint64_t> fault_reads{0};   // reads that reported kFault (injected)
    std::atomic<uint64_t> damp_writes{0};   // commands in damp mode
    std::atomic<uint64_t> disabled_writes{0};
  } ctr_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

}  // namespace drift::hal
