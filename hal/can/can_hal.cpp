// The non-RT half of CanHal: configuration, bring-up, shutdown and the logger thread.
#include "hal/can/can_hal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "comms/can/mit_codec.hpp"

namespace drift::hal {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

CanHal::CanHal(const config::Config& cfg, CanHalConfig can, const cc::Clock& clock)
    : cfg_(cfg), can_(std::move(can)), clock_(clock) {}

CanHal::~CanHal() {
  if (active_) (void)deactivate();
  stopKeepAlive();
  if (logger_running_.exchange(false, std::memory_order_relaxed)) logger_.join();
}

HalCapabilities CanHal::capabilities() const {
  // CiA 402 CSP has no damping mode: kDamp holds the measured position on those joints.
  bool damp = true;
  for (const auto& m : can_.motors)
    damp = damp && m.protocol == CanProtocol::kMit;
  return {.damp = damp};
}

Result<void> CanHal::configure() {
  if (configured_) return makeError("hal.can: configure() called twice");
  const size_t n = cfg_.robot.joints.size();
  if (can_.motors.size() != n || n > config::kMaxJoints) {
    return makeError("hal.can: " + std::to_string(can_.motors.size()) + " motors for " +
                     std::to_string(n) + " joints");
  }
  motors_.resize(n);
  for (const auto& mc : can_.motors) {
    Motor& m = motors_[mc.joint_index];
    m.cfg = &mc;
    m.joint = &cfg_.robot.joints[mc.joint_index];
    m.index = static_cast<uint16_t>(mc.joint_index);
    m.q = 0.5 * (m.joint->position_min + m.joint->position_max);
    if (mc.protocol == CanProtocol::kMit) {
      // Half a 12-bit code below the range's end: only the saturated top code exceeds it.
      const double half_code = 0.5 * (mc.range.v_max - mc.range.v_min) / 4095.0;
      m.v_limit = (std::max(std::abs(mc.range.v_min), std::abs(mc.range.v_max)) - half_code) /
                  mc.gear_ratio;
    } else {
      m.v_limit = can_.feedback.velocity_factor * m.joint->velocity_max;
    }
  }
  if (!can_.frame_log.empty()) {
    auto log = cc::FrameLog::open(can_.frame_log);
    if (!log) return makeError("hal.can.frame_log: " + log.error());
    frame_log_ = std::move(log.value());
  }
  buses_.resize(can_.buses.size());
  for (size_t b = 0; b < buses_.size(); ++b) {
    Bus& bus = buses_[b];
    bus.cfg = &can_.buses[b];
    bus.routes.assign(CAN_SFF_MASK + 1, Route{});
    for (uint16_t i = 0; i < motors_.size(); ++i) {
      const CanMotorConfig& c = *motors_[i].cfg;
      if (c.bus != b) continue;
      bus.motors.push_back(i);
      if (c.protocol == CanProtocol::kMit) {
        bus.routes[c.reply_id] = Route{-1, RouteKind::kMitReply};
      } else {
        bus.has_cia = true;
        const auto node = static_cast<uint8_t>(c.id);
        const auto mi = static_cast<int16_t>(i);
        bus.routes[cia::cobTpdo1(node)] = Route{mi, RouteKind::kTpdo1};
        bus.routes[cia::cobTpdo2(node)] = Route{mi, RouteKind::kTpdo2};
        bus.routes[cia::cobEmcy(node)] = Route{mi, RouteKind::kEmcy};
        bus.routes[cia::cobHeartbeat(node)] = Route{mi, RouteKind::kHeartbeat};
        bus.routes[cia::cobSdoTx(node)] = Route{mi, RouteKind::kSdo};
      }
    }
    // Enough for every reply of a few late ticks plus error frames; bounded so that a babbling
    // node cannot keep the RT thread in read().
    bus.rx_budget = static_cast<uint32_t>(8 * bus.motors.size() + 32);
    cc::CanSocketOptions opts;
    opts.fd_frames = bus.cfg->fd;
    opts.err_mask = cc::kDefaultErrMask;
    opts.rcvbuf_bytes = 1 << 20;
    // Only the ids this bus routes reach the HAL (kernel filters on real interfaces).
    for (uint32_t id = 0; id <= CAN_SFF_MASK; ++id) {
      if (bus.routes[id].kind != RouteKind::kNone)
        opts.filters.push_back({id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
    }
    auto sock = cc::CanSocket::open(bus.cfg->interface, opts);
    if (!sock) return makeError("hal.can.buses '" + bus.cfg->name + "': " + sock.error());
    bus.sock = std::move(sock.value());
    if (frame_log_) bus.log_iface = frame_log_->addInterface(bus.cfg->name);
  }
  counters_.bus_count = static_cast<uint32_t>(buses_.size());
  counters_.motor_count = static_cast<uint32_t>(motors_.size());
  tick_ns_ = cfg_.rates.tickPeriodNs();
  configured_ = true;
  return {};
}

void CanHal::emit(const std::string& line) const {
  if (sink_) {
    sink_(line);
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
}

void CanHal::flushLog() {
  std::lock_guard<std::mutex> lk(log_mu_);
  CanEvent e;
  while (events_.tryPop(e))
    emit(formatEvent(e));
}

void CanHal::loggerLoop() {
  while (logger_running_.load(std::memory_order_relaxed)) {
    flushLog();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  flushLog();
}

void CanHal::idle() const {
  if (idle_) {
    idle_();
  } else {
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

std::string CanHal::powerUpFault(const Motor& m) const {
  char buf[200];
  if (m.have_603f) {
    std::snprintf(buf, sizeof buf, " powered up in fault: error code 0x%04X (0x603F: %s)",
                  m.error_603f, cia::emcyText(static_cast<uint16_t>(m.error_603f)));
  } else {
    std::snprintf(buf, sizeof buf,
                  " powered up in fault; reading its error code (0x603F) was aborted: 0x%08X (%s)",
                  m.sdo_abort, cia::sdoAbortText(m.sdo_abort));
  }
  return describeMotor(m) + buf;
}

Result<void> CanHal::bringUp() {
  const int64_t t0 = clock_.nowNs();
  const int64_t deadline = t0 + static_cast<int64_t>(can_.bringup_timeout_s * 1e9);
  constexpr int64_t kMitPeriod = 10'000'000;   // enter / keep-alive resend period
  constexpr int64_t kSdoPeriod = 100'000'000;  // SDO / NMT resend period
  const int64_t cia_period = std::max<int64_t>(tick_ns_, 1'000'000);
  int64_t next_mit = t0, next_cia = t0, next_sdo = t0;
  for (Motor& m : motors_) {
    m.stage = BringUp::kStart;
    m.replied = false;
    m.faulted = false;
    m.cause = CanFaultCause::kNone;
    m.have_position = false;
    m.sampled = false;
    m.sdo_abort = 0;
    m.last_cw = 0;
    m.have_603f = false;
    m.error_603f = 0;
    m.mit_status = 0;
    m.react = Reaction::kNone;
    m.recovering = false;
  }
  for (;;) {
    const int64_t now = clock_.nowNs();
    for (size_t b = 0; b < buses_.size(); ++b) {
      drainBus(buses_[b], static_cast<uint8_t>(b), now, 4096);
    }
    // Implausible feedback refuses activation before any stiff command could go out.
    std::string refused;
    for (const Motor& m : motors_) {
      if (feedbackRefused(m)) {
        refused += " " + describeMotor(m) + ": " + describeFeedback(m, m.cause, m.bad_value) + ";";
      }
    }
    if (!refused.empty()) return makeError("hal.can: refusing activation:" + refused);
    bool all_done = true;
    for (Motor& m : motors_) {
      if (m.cfg->protocol == CanProtocol::kMit) {
        // A Damiao motor confirms motor mode in its status nibble (0x1 enabled, 0x0 disabled).
        const bool entered =
            m.cfg->range.reply != mit::ReplyFormat::kDamiao8 || m.mit_status == 0x1;
        if (m.stage == BringUp::kStart && m.replied && entered) {
          m.stage = m.cfg->zero_on_start ? BringUp::kEntered : BringUp::kDone;
        } else if (m.stage == BringUp::kZeroed && m.replied) {
          m.stage = BringUp::kDone;
        }
      } else if (m.stage == BringUp::kEnabling && m.have_position &&
                 m.drive == cia::DriveState::kOperationEnabled) {
        m.stage = BringUp::kDone;
      } else if (m.stage == BringUp::kEnabling && m.have_position && !m.have_603f &&
                 m.drive == cia::DriveState::kFault) {
        m.stage = BringUp::kFaultAtStart;  // read why (0x603F) before deciding
      } else if (m.stage == BringUp::kFaultAtStart && (m.have_603f || m.sdo_abort != 0)) {
        const std::string what = powerUpFault(m);
        if (!can_.fault_reset_on_start) {
          return makeError("hal.can: refusing activation: " + what +
                           "; clear the cause and reset or power-cycle the drive, or set "
                           "hal.can.fault_reset_on_start: true");
        }
        std::lock_guard<std::mutex> lk(log_mu_);
        emit("can: " + what + "; resetting it (hal.can.fault_reset_on_start: true)");
        m.have_603f = true;  // once: a drive that faults again is refused by the deadline
        m.stage = BringUp::kEnabling;
      }
      all_done = all_done && m.stage == BringUp::kDone;
    }
    if (all_done) return {};
    if (now > deadline) {
      std::string msg = "hal.can: bring-up timed out after " +
                        std::to_string(static_cast<int>(can_.bringup_timeout_s * 1e3)) + " ms:";
      for (const Motor& m : motors_) {
        if (m.stage == BringUp::kDone) continue;
        msg += " " + describeMotor(m) + " ";
        switch (m.stage) {
          case BringUp::kStart:
            msg += m.replied ? "answered 'enter motor mode' with status 'disabled' (Damiao "
                               "status 0x0), refusing it;"
                             : "did not answer 'enter motor mode';";
            break;
          case BringUp::kFaultAtStart:
            msg += "powered up in fault and did not answer the SDO read of 0x603F (error code);";
            break;
          case BringUp::kZeroed:
            msg += "did not answer 'set zero';";
            break;
          case BringUp::kSdo:
            if (m.sdo_abort != 0) {
              char code[16];
              std::snprintf(code, sizeof code, "0x%08X", m.sdo_abort);
              msg += std::string("refused modes of operation = CSP (SDO 0x6060): abort code ") +
                     code + " (" + cia::sdoAbortText(m.sdo_abort) + ");";
            } else {
              msg += "did not acknowledge modes of operation = CSP (SDO 0x6060);";
            }
            break;
          default:
            msg += std::string("stuck in '") + cia::toString(m.drive) + "'" +
                   (m.have_position ? ";" : " without TPDO1;");
        }
      }
      return makeError(msg);
    }
    for (size_t b = 0; b < buses_.size(); ++b) {
      Bus& bus = buses_[b];
      const auto bi = static_cast<uint8_t>(b);
      bool sync = false;
      for (uint16_t mi : bus.motors) {
        Motor& m = motors_[mi];
        const CanMotorConfig& c = *m.cfg;
        if (c.protocol == CanProtocol::kMit) {
          if (now < next_mit) continue;
          if (m.stage == BringUp::kStart) {
            sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kEnter), now);
          } else if (m.stage == BringUp::kEntered) {
            m.replied = false;
            m.sampled = false;  // the position origin moves: no jump check across "set zero"
            sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kZero), now);
            m.stage = BringUp::kZeroed;
          } else if (m.stage == BringUp::kDone) {
            // Zero gains: keeps the motor's command watchdog fed while the others come up.
            cc::Frame f;
            const mit::Command keep{m.q * c.direction * c.gear_ratio + c.zero_offset, 0, 0, 0, 0};
            if (mit::packCommand(c.id, keep, c.range, f)) sendFrame(bus, bi, f, now);
          }
          continue;
        }
        const auto node = static_cast<uint8_t>(c.id);
        if (m.stage == BringUp::kFaultAtStart) {
          if (now >= next_sdo) sendFrame(bus, bi, cia::packSdoRead(node, cia::kErrorCode, 0), now);
          continue;
        }
        if (m.stage == BringUp::kStart || (m.stage == BringUp::kSdo && now >= next_sdo)) {
          sendFrame(bus, bi, cia::nmtFrame(cia::NmtCommand::kPreOperational, node), now);
          sendFrame(bus, bi, cia::packSdoWrite(node, {cia::kModesOfOperation, 0, cia::kModeCsp, 1}),
                    now);
          m.stage = BringUp::kSdo;
        } else if (m.stage == BringUp::kStarted) {
          sendFrame(bus, bi, cia::nmtFrame(cia::NmtCommand::kStart, node), now);
          m.stage = BringUp::kEnabling;
        } else if ((m.stage == BringUp::kEnabling || m.stage == BringUp::kDone) &&
                   now >= next_cia) {
          // Enable only once the actual position is known, so the first target is "stay here".
          const uint16_t cw = m.have_position ? cia::nextControlword(m.drive, true, m.last_cw)
                                              : cia::kCwDisableVoltage;
          m.last_cw = cw;
          sendFrame(bus, bi, cia::packRpdo1(node, {cw, m.position_counts}), now);
          sync = true;
        }
      }
      if (sync) sendFrame(bus, bi, cia::syncFrame(), now);
    }
    if (now >= next_mit) next_mit = now + kMitPeriod;
    if (now >= next_cia) next_cia = now + cia_period;
    if (now >= next_sdo) next_sdo = now + kSdoPeriod;
    idle();
  }
}

Result<void> CanHal::activate() {
  if (!configured_) return makeError("hal.can: activate() before configure()");
  if (active_) return {};
  if (!logger_running_.exchange(true, std::memory_order_relaxed)) {
    logger_ = std::thread([this] { loggerLoop(); });
  }
  fault_latched_ = false;
  counters_.fault_latched.store(false, std::memory_order_relaxed);  // relaxed: telemetry flag
  auto r = bringUp();
  if (!r) {
    sendSafeState(clock_.nowNs(), true);
    return r;
  }
  const int64_t now = clock_.nowNs();
  for (Motor& m : motors_) {
    m.last_reply_ns = now;
    m.last_heartbeat_ns = now;
    m.replied = true;  // the first write() must not count a miss for the bring-up gap
  }
  first_write_pending_ = true;
  startKeepAlive();
  active_ = true;
  const std::string up = "can: " + std::to_string(motors_.size()) + " motors up on " +
                         std::to_string(buses_.size()) + (buses_.size() == 1 ? " bus" : " buses");
  std::lock_guard<std::mutex> lk(log_mu_);  // the logger thread calls the sink too
  emit(up);
  return {};
}

void CanHal::sendSafeState(int64_t now, bool final_disable) {
  for (size_t b = 0; b < buses_.size(); ++b) {
    Bus& bus = buses_[b];
    const auto bi = static_cast<uint8_t>(b);
    bool sync = false;
    for (uint16_t mi : bus.motors) {
      Motor& m = motors_[mi];
      const CanMotorConfig& c = *m.cfg;
      if (c.protocol == CanProtocol::kMit) {
        if (final_disable) {
          sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kExit), now);
        } else {
          cc::Frame f;
          const double g2 = c.gear_ratio * c.gear_ratio;
          const double q = std::clamp(m.q, m.joint->position_min, m.joint->position_max);
          const mit::Command damp{c.direction * c.gear_ratio * q + c.zero_offset, 0, 0,
                                  can_.damp_kd / g2, 0};
          if (mit::packCommand(c.id, damp, c.range, f)) sendFrame(bus, bi, f, now);
        }
        continue;
      }
      const auto node = static_cast<uint8_t>(c.id);
      // A drive still enabled brakes on its quick stop, held until deactivate() sees a
      // standstill; cutting the power stage first would let a loaded axis drop.
      const bool braking = m.drive == cia::DriveState::kOperationEnabled ||
                           m.drive == cia::DriveState::kQuickStopActive;
      const uint16_t cw = final_disable ? cia::kCwDisableVoltage
                          : braking     ? cia::kCwQuickStop
                                        : cia::nextControlword(m.drive, false, m.last_cw);
      m.last_cw = cw;
      sendFrame(bus, bi, cia::packRpdo1(node, {cw, m.position_counts}), now);
      sync = true;
    }
    if (sync) sendFrame(bus, bi, cia::syncFrame(), now);
    if (final_disable) {
      for (uint16_t mi : bus.motors) {
        if (motors_[mi].cfg->protocol == CanProtocol::kCia402) {
          sendFrame(bus, bi,
                    cia::nmtFrame(cia::NmtCommand::kPreOperational,
                                  static_cast<uint8_t>(motors_[mi].cfg->id)),
                    now);
        }
      }
    }
  }
}

std::vector<std::string> CanHal::counterSummary() const {
  std::vector<std::string> out;
  auto ld = [](const std::atomic<uint64_t>& a) {
    return std::to_string(a.load(std::memory_order_relaxed));
  };
  for (size_t b = 0; b < buses_.size(); ++b) {
    const auto& c = counters_.buses[b];
    out.push_back("can: counters bus " + can_.buses[b].name + ": tx " + ld(c.tx) + " tx_dropped " +
                  ld(c.tx_dropped) + " tx_errors " + ld(c.tx_errors) + " rx " + ld(c.rx) +
                  " rx_unknown " + ld(c.rx_unknown) + " rx_malformed " + ld(c.rx_malformed) +
                  " error_frames " + ld(c.error_frames) + " warnings " + ld(c.warnings) +
                  " error_passive " + ld(c.error_passive) + " bus_off " + ld(c.bus_off) +
                  " restarts " + ld(c.restarts) + " state " +
                  cc::toString(static_cast<cc::BusState>(c.state.load(std::memory_order_relaxed))));
  }
  for (const Motor& m : motors_) {
    const auto& c = counters_.motors[m.index];
    out.push_back(
        "can: counters " + describeMotor(m) + ": commands " + ld(c.commands) + " replies " +
        ld(c.replies) + " missed_replies " + ld(c.missed_replies) + " timeouts " + ld(c.timeouts) +
        " malformed " + ld(c.malformed) + " saturated " + ld(c.saturated) + " nonfinite " +
        ld(c.nonfinite) + " emcy " + ld(c.emcy) + " implausible " + ld(c.implausible) + " faults " +
        ld(c.faults) + " cause " +
        toString(static_cast<CanFaultCause>(c.fault_cause.load(std::memory_order_relaxed))));
  }
  return out;
}

Result<void> CanHal::deactivate() {
  if (!active_) return {};
  active_ = false;
  stopKeepAlive();  // activate() without a tick: the keep-alive thread still owns the buses
  // Shutdown: damp (MIT) / shutdown controlword (CiA 402) for a few ticks so that moving joints
  // slow down, then exit motor mode / disable voltage.
  const int64_t period = std::max<int64_t>(tick_ns_, 1'000'000);
  const int64_t start = clock_.nowNs();
  int64_t next = start;
  auto braking = [this] {
    for (const Motor& m : motors_) {
      if (m.cfg->protocol != CanProtocol::kCia402) continue;
      const bool still = m.drive == cia::DriveState::kQuickStopActive &&
                         ((m.statusword & cia::kSwTargetReached) != 0 ||
                          std::abs(m.qd) < can_.quick_stop.standstill_velocity);
      if (m.drive == cia::DriveState::kOperationEnabled ||
          (m.drive == cia::DriveState::kQuickStopActive && !still))
        return true;
    }
    return false;
  };
  const auto qs_timeout = static_cast<int64_t>(can_.quick_stop.timeout_s * 1e9);
  while (clock_.nowNs() - start < 10 * period ||
         (braking() && clock_.nowNs() - start < qs_timeout)) {
    const int64_t now = clock_.nowNs();
    for (size_t b = 0; b < buses_.size(); ++b) {
      drainBus(buses_[b], static_cast<uint8_t>(b), now, 4096);
    }
    if (now >= next) {
      sendSafeState(now, false);
      next = now + period;
    }
    idle();
  }
  sendSafeState(clock_.nowNs(), true);
  if (logger_running_.exchange(false, std::memory_order_relaxed)) logger_.join();
  flushLog();
  for (const auto& line : counterSummary())
    emit(line);
  if (frame_log_) frame_log_->flush();
  return {};
}

void CanHal::describeCounters(HalCounterList& out) const {
  const CanHalCounters& c = counters_;
  constexpr auto kGauge = HalCounterKind::kGauge;
  out.add("can.ticks", c.ticks, HalCounterKind::kTraffic);
  out.add("can.faults", c.faults);
  out.add("can.fault_latched", c.fault_latched, kGauge);
  out.add("can.log_dropped", c.log_dropped);
  // Recoveries are logged by the HAL itself (not kRecovery, which would log them twice).
  out.add("can.recoveries", c.recoveries, HalCounterKind::kTraffic);
  out.add("can.recovery_refused", c.recovery_refused);
  out.add("can.keepalive_frames", c.keepalive_frames, HalCounterKind::kTraffic);
  for (size_t b = 0; b < buses_.size(); ++b) {
    const CanBusCounters& k = c.buses[b];
    const std::string p = "can." + can_.buses[b].name + ".";
    out.add(p + "tx", k.tx, HalCounterKind::kTraffic);
    out.add(p + "tx_dropped", k.tx_dropped);
    out.add(p + "tx_errors", k.tx_errors);
    out.add(p + "rx", k.rx, HalCounterKind::kTraffic);
    out.add(p + "rx_unknown", k.rx_unknown);
    out.add(p + "rx_malformed", k.rx_malformed);
    out.add(p + "rx_errors", k.rx_errors);
    out.add(p + "error_frames", k.error_frames);
    out.add(p + "warnings", k.warnings);
    out.add(p + "error_passive", k.error_passive);
    out.add(p + "bus_off", k.bus_off);
    out.add(p + "restarts", k.restarts);    // a restart is logged by the HAL itself
    out.add(p + "state", k.state, kGauge);  // comms::can::BusState
  }
  for (const Motor& m : motors_) {
    const CanMotorCounters& k = c.motors[m.index];
    // The joint's name where it fits a telemetry slot, its index otherwise.
    std::string p = "can." + m.joint->name + ".";
    if (p.size() + 20 > HalCounterList::kNameMax) p = "can.j" + std::to_string(m.index) + ".";
    out.add(p + "commands", k.commands, HalCounterKind::kTraffic);
    out.add(p + "replies", k.replies, HalCounterKind::kTraffic);
    out.add(p + "missed_replies", k.missed_replies);
    out.add(p + "timeouts", k.timeouts);
    out.add(p + "malformed", k.malformed);
    out.add(p + "saturated", k.saturated);
    out.add(p + "nonfinite", k.nonfinite);
    out.add(p + "faults", k.faults);
    out.add(p + "emcy", k.emcy);
    out.add(p + "implausible", k.implausible);
    out.add(p + "fault_cause", k.fault_cause, kGauge);  // CanFaultCause
    out.add(p + "error_code", k.error_code, kGauge);
    out.add(p + "drive_state", k.drive_state, kGauge);
    out.add(p + "temperature", k.temperature, kGauge);  // degC
    out.add(p + "temp_warnings", k.temp_warnings);
    out.add(p + "step_clamped", k.step_clamped);
    out.add(p + "quick_stops", k.quick_stops, HalCounterKind::kTraffic);
    out.add(p + "quick_stop_timeouts", k.quick_stop_timeouts);
    out.add(p + "recoveries", k.recoveries, HalCounterKind::kTraffic);
  }
}

Result<std::unique_ptr<RobotHal>> makeCanHal(const config::Config& cfg) {
  if (!cfg.hal.can)
    return makeError(cfg.file + ": hal.type is 'can' but there is no hal.can section");
  return std::unique_ptr<RobotHal>(std::make_unique<CanHal>(cfg, *cfg.hal.can));
}

}  // namespace drift::hal
