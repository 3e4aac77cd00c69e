#include "hal/sim/sim_robot.hpp"

#include "hal/sim/joint_dynamics.hpp"

#include <algorithm>
#include <cmath>

#include "base/clock.hpp"

namespace drift::hal {

SimRobot::SimRobot(const config::RobotConfig& robot, const config::SimConfig& sim, double motor_hz)
    : robot_(robot),
      sim_(sim),
      dt_(1.0 / motor_hz),
      n_(static_cast<uint32_t>(robot.joints.size())),
      rng_(sim.seed) {}

Result<void> SimRobot::configure() {
  if (n_ == 0 || n_ > kMaxJoints) return makeError("sim: joint count out of range");
  if (!sim_.initial_position.empty() && sim_.initial_position.size() != n_) {
    return makeError("sim: initial_position needs one value per joint");
  }
  std::vector<double> q0(n_);
  for (uint32_t i = 0; i < n_; ++i) {
    const auto& j = robot_.joints[i];
    q0[i] = sim_.initial_position.empty() ? 0.5 * (j.position_min + j.position_max)
                                          : sim_.initial_position[i];
  }
  resetPose(q0);
  latency_ring_.assign(sim_.command_latency_ticks + 1, applied_);
  return {};
}

void SimRobot::resetPose(const std::vector<double>& q) {
  truth_ = RobotState{};
  truth_.joints = n_;
  applied_ = Command{};
  applied_.joints = n_;
  applied_.mode = CommandMode::kDisabled;
  for (uint32_t i = 0; i < n_ && i < q.size(); ++i) {
    truth_.position[i] = q[i];
    applied_.position[i] = q[i];
  }
  std::fill(latency_ring_.begin(), latency_ring_.end(), applied_);
}

Result<void> SimRobot::activate() {
  if (latency_ring_.empty()) return makeError("sim: activate() before configure()");
  active_ = true;
  return {};
}

Result<void> SimRobot::deactivate() {
  active_ = false;
  return {};
}

namespace {
// Single-writer increment (RT thread only, see SimRobot::Counters).
void bump(std::atomic<uint64_t>& c) noexcept {
  c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}
}  // namespace

void SimRobot::describeCounters(HalCounterList& out) const {
  out.add("sim.reads", ctr_.reads, HalCounterKind::kTraffic);
  out.add("sim.writes", ctr_.writes, HalCounterKind::kTraffic);
  out.add("sim.write_errors", ctr_.write_errors);
  out.add("sim.fault_reads", ctr_.fault_reads);
  out.add("sim.damp_writes", ctr_.damp_writes, HalCounterKind::kTraffic);
  out.add("sim.disabled_writes", ctr_.disabled_writes, HalCounterKind::kTraffic);
}

HalStatus SimRobot::read(RobotState& state) noexcept {
  bump(ctr_.reads);
  state = truth_;
  state.stamp_ns = base::monotonicNs();
  if (sim_.position_noise > 0.0 || sim_.velocity_noise > 0.0) {
    for (uint32_t i = 0; i < n_; ++i) {
      state.position[i] += sim_.position_noise * gauss_(rng_);
      state.velocity[i] += sim_.velocity_noise * gauss_(rng_);
    }
  }
  if (fault_) {
    bump(ctr_.fault_reads);
    return HalStatus::kFault;
  }
  return HalStatus::kOk;
}

HalStatus SimRobot::write(const Command& cmd) noexcept {
  if (!active_ || cmd.joints != n_) {
    bump(ctr_.write_errors);
    return HalStatus::kError;
  }
  bump(ctr_.writes);
  if (cmd.mode == CommandMode::kDamp) bump(ctr_.damp_writes);
  if (cmd.mode == CommandMode::kDisabled) bump(ctr_.disabled_writes);
  // Latency ring: slot ticks_ % size holds the command that takes effect now.
  const size_t sz = latency_ring_.size();
  latency_ring_[(ticks_ + sz - 1) % sz] = cmd;
  applied_ = latency_ring_[ticks_ % sz];
  ++ticks_;
  const double h = dt_ / sim_.substeps;
  for (uint32_t s = 0; s < sim_.substeps; ++s)
    integrate(h);
  return HalStatus::kOk;
}

void SimRobot::integrate(double h) noexcept {
  for (uint32_t i = 0; i < n_; ++i) {
    const auto& j = robot_.joints[i];
    const double q = truth_.position[i];
    const double qd = truth_.velocity[i];
    double tau = 0.0;
    switch (applied_.mode) {
      case CommandMode::kPosition:
        tau = applied_.kp[i] * (applied_.position[i] - q) +
              applied_.kd[i] * (applied_.velocity[i] - qd) + applied_.effort[i];
        break;
      case CommandMode::kDamp:
        tau = -applied_.kd[i] * qd;
        break;
      case CommandMode::kDisabled:
        tau = 0.0;
        break;
    }
    JointTruth st{q, qd, 0.0};
    stepJoint(j, sim_, tau, h, st);
    truth_.position[i] = st.position;
    truth_.velocity[i] = st.velocity;
    truth_.effort[i] = st.effort;
  }
}

}  // namespace drift::hal
