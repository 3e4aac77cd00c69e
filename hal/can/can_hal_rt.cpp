// The RT half of CanHal: read(), write() and everything they call. All RT-safe: no allocation,
// no locks, no blocking syscalls (the sockets are non-blocking), bounded loops.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "comms/can/mit_codec.hpp"
#include "hal/can/can_hal.hpp"

namespace drift::hal {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

namespace {
constexpr uint32_t kCountsMax = 2'000'000'000U;

inline void storeRelaxed(std::atomic<uint8_t>& a, uint8_t v) noexcept {
  a.store(v, std::memory_order_relaxed);  // relaxed: state code for telemetry only
}
}  // namespace

void CanHal::event(CanEventKind kind, uint8_t bus, uint16_t motor, uint32_t a, uint32_t b,
                   int64_t now) noexcept {
  if (!events_.tryPush(CanEvent{now, kind, bus, motor, a, b})) bumpCounter(counters_.log_dropped);
}

void CanHal::malformedEvent(uint8_t bi, uint16_t motor, const cc::Frame& f, uint64_t n,
                            int64_t now) noexcept {
  // 1st, 2nd, 4th, 8th, ...: a motor answering garbage every tick must not flood the log.
  if (!isPowerOfTwo(n)) return;
  event(CanEventKind::kMalformed, bi, motor, f.rawId(),
        (static_cast<uint32_t>(std::min<uint64_t>(n, 0xFFFFFF)) << 8) | f.len, now);
}

void CanHal::latchFault(Motor& m, CanFaultCause cause, uint32_t detail, int64_t now) noexcept {
  if (m.faulted) return;
  m.faulted = true;
  m.cause = cause;
  fault_latched_ = true;
  auto& mc = counters_.motors[m.index];
  bumpCounter(mc.faults);
  bumpCounter(counters_.faults);
  storeRelaxed(mc.fault_cause, static_cast<uint8_t>(cause));
  counters_.fault_latched.store(true, std::memory_order_relaxed);  // relaxed: telemetry flag
  event(CanEventKind::kMotorFault, static_cast<uint8_t>(m.cfg->bus), m.index,
        static_cast<uint32_t>(cause), detail, now);
}

void CanHal::refuseFeedback(Motor& m, CanFaultCause cause, double value, int64_t now) noexcept {
  bumpCounter(counters_.motors[m.index].implausible);
  if (!m.faulted) m.bad_value = value;
  const auto v = static_cast<float>(value);
  uint32_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  latchFault(m, cause, bits, now);
}

bool CanHal::plausiblePosition(Motor& m, double q, int64_t now) noexcept {
  // Once a motor's feedback was refused, none of it is trusted again (a jump would otherwise be
  // "explained" by the time that passed since the last plausible sample).
  if (feedbackRefused(m)) return false;
  const config::JointConfig& j = *m.joint;
  const FeedbackLimits& fb = can_.feedback;
  if (!std::isfinite(q)) {
    refuseFeedback(m, CanFaultCause::kFeedbackNonFinite, q, now);
    return false;
  }
  if (q < j.position_min - fb.position_margin || q > j.position_max + fb.position_margin) {
    refuseFeedback(m, CanFaultCause::kFeedbackPosition, q, now);
    return false;
  }
  if (m.sampled) {
    const double dt = static_cast<double>(now - m.sample_ns) * 1e-9;
    const double step = q - m.sample_q;
    if (std::abs(step) > m.v_limit * dt + fb.position_margin) {
      refuseFeedback(m, CanFaultCause::kFeedbackJump, step, now);
      return false;
    }
  }
  m.sampled = true;
  m.sample_q = q;
  m.sample_ns = now;
  return true;
}

bool CanHal::plausibleVelocity(Motor& m, double qd, int64_t now) noexcept {
  if (feedbackRefused(m)) return false;
  if (!std::isfinite(qd)) {
    refuseFeedback(m, CanFaultCause::kFeedbackNonFinite, qd, now);
    return false;
  }
  if (std::abs(qd) > m.v_limit) {
    refuseFeedback(m, CanFaultCause::kFeedbackVelocity, qd, now);
    return false;
  }
  return true;
}

void CanHal::sendFrame(Bus& bus, uint8_t bi, const cc::Frame& f, int64_t now) noexcept {
  auto& bc = counters_.buses[bi];
  const cc::IoStatus s = bus.sock->send(f);
  if (s == cc::IoStatus::kOk) {
    bumpCounter(bc.tx);
    if (frame_log_) frame_log_->logFromRT(now, bus.log_iface, f);
  } else if (s == cc::IoStatus::kNoBuffer || s == cc::IoStatus::kWouldBlock) {
    // The TX queue is full: drop this frame (the next tick sends a fresher one) and count it.
    bumpCounter(bc.tx_dropped);
    const uint64_t n = bc.tx_dropped.load(std::memory_order_relaxed);
    if (isPowerOfTwo(n))
      event(CanEventKind::kTxDropped, bi, 0xFFFF, static_cast<uint32_t>(n), 0, now);
  } else {
    bumpCounter(bc.tx_errors);
    // Logged once per bus: an interface that is down fails every frame of every tick.
    if (bc.tx_errors.load(std::memory_order_relaxed) == 1)
      event(CanEventKind::kIoError, bi, 0xFFFF, static_cast<uint32_t>(s), 0, now);
  }
}

void CanHal::handleErrorFrame(Bus& bus, uint8_t bi, const cc::Frame& f, int64_t now) noexcept {
  auto& bc = counters_.buses[bi];
  bumpCounter(bc.error_frames);
  const cc::BusErrorInfo e = cc::decodeErrorFrame(f);
  const cc::BusState prev = bus.state;
  bus.state = cc::nextBusState(prev, e);
  storeRelaxed(bc.state, static_cast<uint8_t>(bus.state));
  if (e.warning && !e.error_passive) bumpCounter(bc.warnings);
  if (e.error_passive) bumpCounter(bc.error_passive);
  if (bus.state != prev) {
    event(CanEventKind::kBusState, bi, 0xFFFF, static_cast<uint32_t>(bus.state),
          (uint32_t{e.tx_errors} << 8) | e.rx_errors, now);
  }
  if (e.bus_off) {
    bumpCounter(bc.bus_off);
    for (uint16_t mi : bus.motors)
      latchFault(motors_[mi], CanFaultCause::kBusOff, bi, now);
  } else if (e.error_passive && can_.error_passive_is_fault) {
    for (uint16_t mi : bus.motors)
      latchFault(motors_[mi], CanFaultCause::kErrorPassive, bi, now);
  }
  if (e.restarted) {
    bumpCounter(bc.restarts);
    if (can_.bus_off_recovery == BusOffRecovery::kRestart) {
      uint32_t n = 0;
      for (uint16_t mi : bus.motors) {
        Motor& m = motors_[mi];
        if (m.faulted && m.cause == CanFaultCause::kBusOff) {
          m.faulted = false;
          m.cause = CanFaultCause::kNone;
          m.reenable = m.cfg->protocol == CanProtocol::kMit;
          m.last_reply_ns = now;  // a fresh timeout window for the re-enabled motor
          m.last_heartbeat_ns = now;
          storeRelaxed(counters_.motors[mi].fault_cause, 0);
          event(CanEventKind::kMotorRecovered, bi, m.index, 0, 0, now);
          ++n;
        }
      }
      fault_latched_ =
          std::any_of(motors_.begin(), motors_.end(), [](const Motor& m) { return m.faulted; });
      counters_.fault_latched.store(fault_latched_, std::memory_order_relaxed);  // relaxed: flag
      event(CanEventKind::kBusRestarted, bi, 0xFFFF, n, 0, now);
    } else {
      event(CanEventKind::kBusRestarted, bi, 0xFFFF, 0, 1, now);
    }
  }
}

void CanHal::handleMitReply(Bus& bus, uint8_t bi, const cc::Frame& f, int64_t now) noexcept {
  // Several motors usually share one reply id (the host's "master id"): the payload names the
  // motor, and each model's layout says where.
  Motor* match = nullptr;
  uint32_t payload_id = 0xFFFF;  // as the first motor on this reply id decodes it
  for (uint16_t mi : bus.motors) {
    Motor& m = motors_[mi];
    if (m.cfg->protocol != CanProtocol::kMit || m.cfg->reply_id != f.rawId()) continue;
    const auto id = mit::replyMotorId(f, m.cfg->range.reply);
    if (id && payload_id == 0xFFFF) payload_id = *id;
    const uint32_t mask = m.cfg->range.reply == mit::ReplyFormat::kDamiao8 ? 0x0FU : 0xFFU;
    if (id && *id == (m.cfg->id & mask)) {
      match = &m;
      break;
    }
  }
  auto& bc = counters_.buses[bi];
  if (match == nullptr) {
    bumpCounter(bc.rx_unknown);
    const uint64_t n = bc.rx_unknown.load(std::memory_order_relaxed);
    if (isPowerOfTwo(n)) {
      event(CanEventKind::kUnknownMitId, bi, 0xFFFF, f.rawId(),
            (payload_id << 16) | static_cast<uint32_t>(std::min<uint64_t>(n, 0xFFFF)), now);
    }
    return;
  }
  Motor& m = *match;
  auto& mc = counters_.motors[m.index];
  const auto rep = mit::parseReply(f, m.cfg->range);
  if (!rep) {
    bumpCounter(bc.rx_malformed);
    bumpCounter(mc.malformed);
    malformedEvent(bi, m.index, f, mc.malformed.load(std::memory_order_relaxed), now);
    latchFault(m, CanFaultCause::kMalformedReply, f.len, now);
    return;
  }
  const CanMotorConfig& c = *m.cfg;
  m.last_reply_ns = now;
  const double q = c.direction * (rep->p - c.zero_offset) / c.gear_ratio;
  const double qd = c.direction * rep->v / c.gear_ratio;
  // Before "set zero" the reply of a zero_on_start motor is in the encoder's own frame: nothing
  // to check it against. Otherwise an implausible reply is refused whole (the state keeps the
  // last plausible sample).
  const bool before_zero =
      c.zero_on_start && (m.stage == BringUp::kStart || m.stage == BringUp::kEntered);
  if (before_zero) {
    m.q = q;
  } else if (plausiblePosition(m, q, now) && plausibleVelocity(m, qd, now)) {
    m.q = q;
    m.qd = qd;
    m.tau = c.direction * rep->t * c.gear_ratio;
    noteRawPosition(m, rep->p, now);
  }
  m.replied = true;
  m.mit_status = rep->error;
  bumpCounter(mc.replies);
  storeRelaxed(mc.error_code, rep->error);
  mc.temperature.store(rep->temperature, std::memory_order_relaxed);  // relaxed: telemetry
  if (mit::isFaultCode(c.range.reply, rep->error)) {
    latchFault(m, CanFaultCause::kMotorError, rep->error, now);
  } else if (active_ && c.range.reply == mit::ReplyFormat::kDamiao8 && rep->error == 0x0 &&
             !m.recovering && m.react != Reaction::kDisabled) {
    // Damiao status 0 = "disabled": the motor left motor mode by itself (or never entered it).
    latchFault(m, CanFaultCause::kMotorDisabled, 0, now);
  }
  if (c.range.reply != mit::ReplyFormat::kCheetah6) checkTemperature(m, rep->temperature, now);
}

void CanHal::handleFrame(Bus& bus, uint8_t bi, const cc::Frame& f, int64_t now) noexcept {
  if (frame_log_) frame_log_->logFromRT(now, bus.log_iface, f);
  if (f.isError()) {
    handleErrorFrame(bus, bi, f, now);
    return;
  }
  auto& bc = counters_.buses[bi];
  bumpCounter(bc.rx);
  const Route r =
      (!f.isExtended() && f.rawId() < bus.routes.size()) ? bus.routes[f.rawId()] : Route{};
  if (r.kind == RouteKind::kNone) {
    bumpCounter(bc.rx_unknown);
    const uint64_t n = bc.rx_unknown.load(std::memory_order_relaxed);
    if (isPowerOfTwo(n))
      event(CanEventKind::kUnknownId, bi, 0xFFFF, f.rawId(),
            static_cast<uint32_t>(std::min<uint64_t>(n, 0xFFFF)), now);
    return;
  }
  if (r.kind == RouteKind::kMitReply) {
    handleMitReply(bus, bi, f, now);
    return;
  }
  Motor& m = motors_[static_cast<size_t>(r.motor)];
  auto& mc = counters_.motors[m.index];
  auto malformed = [&]() {
    bumpCounter(bc.rx_malformed);
    bumpCounter(mc.malformed);
    malformedEvent(bi, m.index, f, mc.malformed.load(std::memory_order_relaxed), now);
    latchFault(m, CanFaultCause::kMalformedReply, f.len, now);
  };
  const CanMotorConfig& c = *m.cfg;
  switch (r.kind) {
    case RouteKind::kTpdo1: {
      const auto p = cia::parseTpdo1(f);
      if (!p) return malformed();
      m.drive = cia::decodeStatusword(p->statusword);
      m.statusword = p->statusword;
      storeRelaxed(mc.drive_state, static_cast<uint8_t>(m.drive));
      m.last_reply_ns = now;
      const double q =
          c.direction * (p->position / c.counts_per_rad - c.zero_offset) / c.gear_ratio;
      if (plausiblePosition(m, q, now)) {
        m.position_counts = p->position;
        m.have_position = true;
        m.q = q;
        noteRawPosition(m, static_cast<double>(p->position), now);
      }
      m.replied = true;
      bumpCounter(mc.replies);
      // A recovering drive is in Fault until the fault reset it is being sent takes effect.
      if (active_ && !m.recovering &&
          (m.drive == cia::DriveState::kFault ||
           m.drive == cia::DriveState::kFaultReactionActive)) {
        latchFault(m, CanFaultCause::kDriveFault, p->statusword, now);
      }
      break;
    }
    case RouteKind::kTpdo2: {
      const auto p = cia::parseTpdo2(f);
      if (!p) return malformed();
      const double qd = c.direction * (p->velocity / c.counts_per_rad) / c.gear_ratio;
      if (plausibleVelocity(m, qd, now)) m.qd = qd;
      m.tau = c.direction * p->torque_permille * 1e-3 * m.joint->effort_max;
      break;
    }
    case RouteKind::kEmcy: {
      const auto e = cia::parseEmcy(f);
      if (!e) return malformed();
      bumpCounter(mc.emcy);
      if (e->code != 0) latchFault(m, CanFaultCause::kEmcy, e->code, now);
      break;
    }
    case RouteKind::kHeartbeat: {
      const auto s = cia::parseHeartbeat(f, static_cast<uint8_t>(c.id));
      if (!s) return malformed();
      m.nmt = *s;
      m.last_heartbeat_ns = now;
      if (active_ && !m.recovering && *s != cia::NmtState::kOperational) {
        latchFault(m, CanFaultCause::kNmtState, static_cast<uint32_t>(*s), now);
      }
      break;
    }
    case RouteKind::kSdo: {
      uint32_t abort = 0;
      if (m.stage == BringUp::kFaultAtStart) {
        uint32_t value = 0;
        const auto up = cia::parseSdoUpload(f, cia::kErrorCode, 0, &value, &abort);
        if (up) {
          m.error_603f = *up ? value : abort;
          m.have_603f = *up;
          m.sdo_abort = *up ? 0 : abort;
        }
        break;
      }
      const auto ack = cia::parseSdoResponse(f, cia::kModesOfOperation, 0, &abort);
      if (m.stage == BringUp::kSdo && ack) {
        if (*ack) {
          m.stage = BringUp::kStarted;
        } else {
          m.sdo_abort = abort;
        }
      }
      break;
    }
    default:
      break;
  }
}

void CanHal::drainBus(Bus& bus, uint8_t bi, int64_t now, uint32_t budget) noexcept {
  cc::Frame f;
  for (uint32_t i = 0; i < budget; ++i) {
    const cc::IoStatus s = bus.sock->receive(f);
    if (s == cc::IoStatus::kWouldBlock) return;
    if (s != cc::IoStatus::kOk) {
      auto& errs = counters_.buses[bi].rx_errors;
      bumpCounter(errs);
      if (errs.load(std::memory_order_relaxed) == 1)  // once per bus, like send errors
        event(CanEventKind::kIoError, bi, 0xFFFF, static_cast<uint32_t>(s), 1, now);
      return;
    }
    handleFrame(bus, bi, f, now);
  }
}

HalStatus CanHal::read(RobotState& state) noexcept {
  if (!active_) return HalStatus::kError;
  const int64_t now = clock_.nowNs();
  if (!rt_has_buses_) {
    // The keep-alive thread owns the buses until the first write() (can_hal_keepalive.cpp):
    // report what bring-up measured; nothing here is written by that thread.
    for (const Motor& m : motors_) {
      state.position[m.index] = m.q;
      state.velocity[m.index] = m.qd;
      state.effort[m.index] = m.tau;
    }
    state.joints = static_cast<uint32_t>(motors_.size());
    state.stamp_ns = now;
    return HalStatus::kOk;  // bring-up refused activation unless every motor replied
  }
  for (size_t b = 0; b < buses_.size(); ++b) {
    drainBus(buses_[b], static_cast<uint8_t>(b), now, buses_[b].rx_budget);
  }
  bool any = false;
  for (Motor& m : motors_) {
    // Before the first command there is nothing a motor could be late in answering.
    if (!m.faulted && !first_write_pending_) {
      const int64_t silent = now - m.last_reply_ns;
      if (silent > static_cast<int64_t>(m.cfg->reply_timeout_s * 1e9)) {
        bumpCounter(counters_.motors[m.index].timeouts);
        latchFault(m, CanFaultCause::kReplyTimeout,
                   static_cast<uint32_t>(std::min<int64_t>(silent / 1000, UINT32_MAX)), now);
      } else if (m.cfg->protocol == CanProtocol::kCia402 && m.cfg->heartbeat_timeout_s > 0.0 &&
                 now - m.last_heartbeat_ns >
                     static_cast<int64_t>(m.cfg->heartbeat_timeout_s * 1e9)) {
        latchFault(m, CanFaultCause::kHeartbeatTimeout,
                   static_cast<uint32_t>(
                       std::min<int64_t>((now - m.last_heartbeat_ns) / 1000, UINT32_MAX)),
                   now);
      }
    }
    any = any || m.replied;
    state.position[m.index] = m.q;
    state.velocity[m.index] = m.qd;
    state.effort[m.index] = m.tau;
  }
  state.joints = static_cast<uint32_t>(motors_.size());
  state.stamp_ns = now;
  if (fault_latched_) return HalStatus::kFault;
  return any ? HalStatus::kOk : HalStatus::kNoData;
}

void CanHal::sendMit(Bus& bus, uint8_t bi, Motor& m, const Command& cmd, int64_t now) noexcept {
  const CanMotorConfig& c = *m.cfg;
  const config::JointConfig& j = *m.joint;
  auto& mc = counters_.motors[m.index];
  if (m.reenable) {
    m.reenable = false;
    sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kEnter), now);
    return;
  }
  if (fault_latched_ && m.react == Reaction::kDisabled) {
    sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kExit), now);
    return;
  }
  const uint32_t i = m.index;
  double p = m.q, v = 0.0, t = 0.0, kp = 0.0, kd = 0.0;
  if (fault_latched_) {
    if (m.react == Reaction::kHold) {
      p = m.hold_q;
      kp = j.kp;
      kd = j.kd;
    } else {
      kd = can_.damp_kd;  // damp, and MIT's "quick stop": damp until the joint stands still
    }
  } else {
    switch (cmd.mode) {
      case CommandMode::kPosition:
        p = cmd.position[i];
        v = cmd.velocity[i];
        t = cmd.effort[i];
        kp = cmd.kp[i];
        kd = cmd.kd[i];
        break;
      case CommandMode::kDamp:
        kd = cmd.kd[i];
        break;
      case CommandMode::kDisabled:
        break;
    }
    if (!std::isfinite(p) || !std::isfinite(v) || !std::isfinite(t) || !std::isfinite(kp) ||
        !std::isfinite(kd)) {
      bumpCounter(mc.nonfinite);
      latchFault(m, CanFaultCause::kNonFiniteCommand, 0, now);
      p = m.q;
      v = t = kp = 0.0;
      kd = can_.damp_kd;
    }
  }
  // Joint limits first (defence in depth behind the executor's safety filter), then the model
  // ranges inside packCommand(); either clamp is counted.
  double pc = std::clamp(p, j.position_min, j.position_max);
  const bool p_saturated = pc != p;
  if (kp > 0.0) pc = limitStep(m, pc);  // never a stiff step away from the measured position
  if (!fault_latched_) checkStuck(m, pc, kp > 0.0 && cmd.mode == CommandMode::kPosition, now);
  const double vc = std::clamp(v, -j.velocity_max, j.velocity_max);
  const double tc = std::clamp(t, -j.effort_max, j.effort_max);
  const double kpc = std::max(kp, 0.0), kdc = std::max(kd, 0.0);
  const double g = c.gear_ratio, g2 = g * g;
  const mit::Command mcmd{c.direction * g * pc + c.zero_offset, c.direction * g * vc, kpc / g2,
                          kdc / g2, c.direction * tc / g};
  if (p_saturated || vc != v || tc != t || kpc != kp || kdc != kd ||
      mit::saturatedFields(mcmd, c.range) > 0) {
    bumpCounter(mc.saturated);
  }
  cc::Frame f;
  if (!mit::packCommand(c.id, mcmd, c.range, f)) return;  // unreachable: all finite above
  bumpCounter(mc.commands);
  sendFrame(bus, bi, f, now);
}

void CanHal::sendCia(Bus& bus, uint8_t bi, Motor& m, const Command& cmd, int64_t now) noexcept {
  const CanMotorConfig& c = *m.cfg;
  const config::JointConfig& j = *m.joint;
  auto& mc = counters_.motors[m.index];
  bool want_enabled = !fault_latched_ && cmd.mode != CommandMode::kDisabled;
  double target = m.q;  // hold the measured position unless commanded (kDamp: no CSP damping)
  if (want_enabled && cmd.mode == CommandMode::kPosition) {
    const double p = cmd.position[m.index];
    if (!std::isfinite(p)) {
      bumpCounter(mc.nonfinite);
      latchFault(m, CanFaultCause::kNonFiniteCommand, 0, now);
      want_enabled = false;
    } else {
      target = std::clamp(p, j.position_min, j.position_max);
      if (target != p) bumpCounter(mc.saturated);
    }
  }
  uint16_t cw = cia::nextControlword(m.drive, want_enabled, m.last_cw);
  if (fault_latched_) {
    switch (m.react) {
      case Reaction::kQuickStop:
        // Held until the drive reports a standstill (advanceReaction), never disabled before.
        if (m.drive == cia::DriveState::kOperationEnabled ||
            m.drive == cia::DriveState::kQuickStopActive)
          cw = cia::kCwQuickStop;
        break;
      case Reaction::kHold:
        target = m.hold_q;
        // Transition 16 (quick stop active -> operation enabled); otherwise the enable sequence.
        cw = m.drive == cia::DriveState::kQuickStopActive
                 ? cia::kCwEnableOperation
                 : (m.drive == cia::DriveState::kFault
                        ? cia::kCwDisableVoltage
                        : cia::nextControlword(m.drive, true, m.last_cw));
        break;
      case Reaction::kDamp:
        cw = cia::kCwDisableVoltage;  // after the quick stop: power stage off (brake)
        break;
      default:
        break;
    }
  }
  if (cw == cia::kCwEnableOperation) target = limitStep(m, target);
  if (!fault_latched_) checkStuck(m, target, m.drive == cia::DriveState::kOperationEnabled, now);
  const double counts = (c.direction * c.gear_ratio * target + c.zero_offset) * c.counts_per_rad;
  const double lim = static_cast<double>(kCountsMax);
  const auto tgt = static_cast<int32_t>(std::llround(std::clamp(counts, -lim, lim)));
  m.last_cw = cw;
  bumpCounter(mc.commands);
  sendFrame(bus, bi, cia::packRpdo1(static_cast<uint8_t>(c.id), cia::Rpdo1{cw, tgt}), now);
}

HalStatus CanHal::write(const Command& cmd) noexcept {
  if (!active_) return HalStatus::kError;
  if (cmd.joints != motors_.size()) return HalStatus::kError;
  const int64_t now = clock_.nowNs();
  if (!rt_has_buses_) {
    // A keep-alive round is in flight (a few frames): send nothing now rather than wait; the
    // motors were fed microseconds ago and the next tick takes over.
    if (!takeBusesFromKeepAlive()) return HalStatus::kOk;
    rt_has_buses_ = true;
    // The replies to the keep-alive frames (bounded): the first command is checked against
    // them (plausibility, max_position_step) rather than against the end of bring-up.
    for (size_t b = 0; b < buses_.size(); ++b) {
      drainBus(buses_[b], static_cast<uint8_t>(b), now, 4 * buses_[b].rx_budget);
    }
  }
  bumpCounter(counters_.ticks);
  if (first_write_pending_) {
    first_write_pending_ = false;
    for (Motor& m : motors_) {
      m.last_reply_ns = now;
      m.last_heartbeat_ns = now;
    }
  }
  // acq_rel: the owner's request (and its kRunning store) happens-before what follows.
  if (recovery_req_.exchange(0, std::memory_order_acq_rel) != 0) startRecoveryFromRT(now);
  if (fault_latched_) {
    stepRecoveryFromRT(now);
    for (Motor& m : motors_) {
      if (!m.recovering) advanceReaction(m, now);
    }
  }
  for (size_t b = 0; b < buses_.size(); ++b) {
    Bus& bus = buses_[b];
    const auto bi = static_cast<uint8_t>(b);
    for (uint16_t mi : bus.motors) {
      Motor& m = motors_[mi];
      if (!m.replied) {
        bumpCounter(counters_.motors[m.index].missed_replies);
      }
      if (m.recovering) {
        sendRecovery(bus, bi, m, now);
        m.replied = false;
        continue;
      }
      m.replied = false;
      if (m.cfg->protocol == CanProtocol::kMit) {
        sendMit(bus, bi, m, cmd, now);
      } else {
        sendCia(bus, bi, m, cmd, now);
      }
    }
    // CSP drives latch the RPDOs received since the last SYNC when the next SYNC arrives.
    if (bus.has_cia) sendFrame(bus, bi, cia::syncFrame(), now);
  }
  return HalStatus::kOk;
}

}  // namespace drift::hal
