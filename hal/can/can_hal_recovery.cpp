// CanHal's fault reaction (what each motor is sent while the HAL fault is latched), the
// never-a-step bound, the stuck-encoder and temperature checks, and the recovery that
// `driftctl reset` runs: the bring-up of the faulted motors re-run tick by tick from the RT path
// (docs/safety.md). Everything called from read()/write() here is RT-safe.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "comms/can/mit_codec.hpp"
#include "hal/can/can_hal.hpp"

namespace drift::hal {

namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

namespace {
constexpr uint32_t kRecoveryTimedOut = 0xFF;
constexpr int64_t kNmtPeriod = 100'000'000;

inline void storeRelaxed8(std::atomic<uint8_t>& a, uint8_t v) noexcept {
  a.store(v, std::memory_order_relaxed);  // relaxed: state code for telemetry only
}
}  // namespace

void CanHal::advanceReaction(Motor& m, int64_t now) noexcept {
  const bool cia = m.cfg->protocol == CanProtocol::kCia402;
  const CanFaultState fs = can_.fault_state;
  if (m.react == Reaction::kNone) {
    m.react_ns = now;
    m.hold_q = m.q;
    if (fs == CanFaultState::kDisable) {
      m.react = Reaction::kDisabled;
    } else if (m.faulted) {
      // Its own feedback may be what is wrong: never stiff. A drive brakes on its quick stop.
      m.react = cia ? Reaction::kQuickStop : Reaction::kDamp;
    } else if (fs == CanFaultState::kHold) {
      m.react = Reaction::kHold;
    } else if (fs == CanFaultState::kQuickStopThenHold || cia) {
      m.react = Reaction::kQuickStop;
    } else {
      m.react = Reaction::kDamp;
    }
    if (m.react == Reaction::kQuickStop) bumpCounter(counters_.motors[m.index].quick_stops);
  } else if (m.faulted && m.react == Reaction::kHold) {
    m.react = cia ? Reaction::kQuickStop : Reaction::kDamp;  // a held motor faulted itself
    m.react_ns = now;
  }
  if (m.react != Reaction::kQuickStop) return;
  bool still = std::abs(m.qd) < can_.quick_stop.standstill_velocity;
  if (cia) {
    // Standstill only counts once the drive confirms the quick stop (statusword 0x0017 ...);
    // a drive that left operation (fault, disabled) has nothing left to brake.
    const bool qs = m.drive == cia::DriveState::kQuickStopActive;
    still = qs ? (still || (m.statusword & cia::kSwTargetReached) != 0)
               : m.drive != cia::DriveState::kOperationEnabled;
  }
  const int64_t elapsed = now - m.react_ns;
  const bool timeout = elapsed > static_cast<int64_t>(can_.quick_stop.timeout_s * 1e9);
  if (!still && !timeout) return;
  if (timeout && !still) bumpCounter(counters_.motors[m.index].quick_stop_timeouts);
  m.react =
      (fs == CanFaultState::kQuickStopThenHold && !m.faulted) ? Reaction::kHold : Reaction::kDamp;
  // a: bit 0 = ended by the timeout, bit 1 = holds next (the logger must not read m.react).
  event(CanEventKind::kQuickStopEnded, static_cast<uint8_t>(m.cfg->bus), m.index,
        ((timeout && !still) ? 1U : 0U) | (m.react == Reaction::kHold ? 2U : 0U),
        static_cast<uint32_t>(std::min<int64_t>(elapsed / 1000, UINT32_MAX)), now);
  m.hold_q = m.q;
  m.react_ns = now;
}

double CanHal::limitStep(Motor& m, double target) noexcept {
  const double b = can_.max_position_step;
  const double lo = m.q - b, hi = m.q + b;
  if (target >= lo && target <= hi) return target;
  bumpCounter(counters_.motors[m.index].step_clamped);
  return std::clamp(target, lo, hi);
}

void CanHal::noteRawPosition(Motor& m, double raw, int64_t now) noexcept {
  if (!m.raw_valid || raw != m.raw_pos) {
    m.raw_valid = true;
    m.raw_pos = raw;
    m.raw_since_ns = now;
    m.cmd_at_change = m.last_target;
  }
}

void CanHal::checkStuck(Motor& m, double target, bool stiff, int64_t now) noexcept {
  const StuckEncoderConfig& se = can_.stuck_encoder;
  if (!stiff || !m.target_valid) {
    m.cmd_at_change = target;  // motion is counted from the first stiff command on
  }
  m.last_target = target;
  m.target_valid = stiff;
  if (!stiff || se.motion <= 0.0 || !m.raw_valid || m.faulted) return;
  const double moved = std::abs(target - m.cmd_at_change);
  if (moved > se.motion && now - m.raw_since_ns >= static_cast<int64_t>(se.time_s * 1e9)) {
    bumpCounter(counters_.motors[m.index].implausible);
    latchFault(m, CanFaultCause::kStuckEncoder,
               static_cast<uint32_t>(std::min<int64_t>((now - m.raw_since_ns) / 1000, UINT32_MAX)),
               now);
  }
}

void CanHal::checkTemperature(Motor& m, int temp, int64_t now) noexcept {
  const MitRange& r = m.cfg->range;
  const double t = temp;
  if (t >= r.temp_fault_c) {
    latchFault(m, CanFaultCause::kOverTemperature, static_cast<uint32_t>(temp), now);
  } else if (t >= r.temp_warn_c && !m.temp_warned) {
    m.temp_warned = true;
    bumpCounter(counters_.motors[m.index].temp_warnings);
    event(CanEventKind::kTempWarning, static_cast<uint8_t>(m.cfg->bus), m.index,
          static_cast<uint32_t>(temp), 0, now);
  } else if (t < r.temp_warn_c - 5.0) {
    m.temp_warned = false;  // 5 degC hysteresis: one line per crossing, not per reply
  }
}

// --- recovery -------------------------------------------------------------------------------

bool CanHal::requestRecovery() {
  if (!active_) return false;
  // relaxed: a telemetry flag, mirrored by the RT thread; a stale false only skips a recovery
  // the executor's reset would then re-latch (and the supervisor asks again).
  if (!counters_.fault_latched.load(std::memory_order_relaxed)) return false;
  recovery_state_.store(static_cast<uint8_t>(RecoveryStatus::kRunning), std::memory_order_relaxed);
  recovery_req_.store(1, std::memory_order_release);  // release: pairs with write()'s exchange
  return true;
}

RecoveryStatus CanHal::recoveryStatus(std::string* reason) {
  // acquire: pairs with the RT thread's release store after the motor/cause/detail fields.
  const auto st = static_cast<RecoveryStatus>(recovery_state_.load(std::memory_order_acquire));
  if (st != RecoveryStatus::kRefused || reason == nullptr) return st;
  const uint32_t mi = recovery_motor_.load(std::memory_order_relaxed);
  const uint32_t cause = recovery_cause_.load(std::memory_order_relaxed);
  const uint32_t detail = recovery_detail_.load(std::memory_order_relaxed);
  if (mi >= motors_.size()) {
    *reason = "hal.can: recovery refused";
    return st;
  }
  const Motor& m = motors_[mi];
  std::string why;
  if (cause == kRecoveryTimedOut) {
    char buf[160];
    if (m.cfg->protocol == CanProtocol::kMit) {
      std::snprintf(buf, sizeof buf, "no enabled reply to 'enter motor mode' within %.0f ms",
                    can_.bringup_timeout_s * 1e3);
    } else {
      std::snprintf(buf, sizeof buf, "not operation enabled within %.0f ms (drive state '%s')",
                    can_.bringup_timeout_s * 1e3,
                    cia::toString(static_cast<cia::DriveState>(detail)));
    }
    why = buf;
  } else {
    // The same text as the FAULT line of that cause.
    CanEvent e;
    e.kind = CanEventKind::kMotorFault;
    e.bus = static_cast<uint8_t>(m.cfg->bus);
    e.motor = m.index;
    e.a = cause;
    e.b = detail;
    why = formatEvent(e);
    const std::string head = "FAULT " + describeMotor(m) + ": ";
    if (const auto p = why.find(head); p != std::string::npos) why = why.substr(p + head.size());
    if (const auto p = why.find("; safe state:"); p != std::string::npos) why.resize(p);
  }
  *reason = "hal.can: " + describeMotor(m) + " did not recover: " + why +
            " (the cause persists; the fault stays latched)";
  return st;
}

void CanHal::startRecoveryFromRT(int64_t now) noexcept {
  recovery_start_ns_ = now;
  uint32_t n = 0;
  for (Motor& m : motors_) {
    m.rec_round = false;
    // The faulted motors, and the ones the reaction switched off (MIT exit / disable state).
    const bool disabled = m.react == Reaction::kDisabled;
    if (!m.faulted && !disabled) continue;
    m.prev_cause = m.cause;
    m.recovering = true;
    m.rec_round = true;
    m.faulted = false;
    m.cause = CanFaultCause::kNone;
    m.sampled = false;  // feedback is checked afresh: no jump check against the pre-fault sample
    m.raw_valid = false;
    m.target_valid = false;
    m.replied = false;
    m.next_resend_ns = now;
    m.last_reply_ns = now;
    m.last_heartbeat_ns = now;
    m.react_ns = now;
    m.last_cw = 0;
    storeRelaxed8(counters_.motors[m.index].fault_cause, 0);
    event(CanEventKind::kRecovering, static_cast<uint8_t>(m.cfg->bus), m.index, 0, 0, now);
    ++n;
  }
  if (n == 0) {
    recovery_state_.store(static_cast<uint8_t>(RecoveryStatus::kDone), std::memory_order_release);
  }
}

void CanHal::stepRecoveryFromRT(int64_t now) noexcept {
  if (recovery_state_.load(std::memory_order_relaxed) !=
      static_cast<uint8_t>(RecoveryStatus::kRunning)) {
    return;  // relaxed: only this thread stores kDone/kRefused
  }
  const bool timed_out =
      now - recovery_start_ns_ > static_cast<int64_t>(can_.bringup_timeout_s * 1e9);
  const Motor* failed = nullptr;
  uint32_t cause = 0, detail = 0;
  bool running = false;
  for (Motor& m : motors_) {
    if (!m.recovering) continue;
    if (m.faulted) {  // a fault latched while re-running its bring-up: the cause persists
      failed = &m;
      cause = static_cast<uint32_t>(m.cause);
      break;
    }
    bool up = false;
    if (m.cfg->protocol == CanProtocol::kMit) {
      const bool damiao = m.cfg->range.reply == mit::ReplyFormat::kDamiao8;
      up = m.replied && (!damiao || m.mit_status == 0x1);
    } else {
      up = m.have_position && m.drive == cia::DriveState::kOperationEnabled &&
           m.nmt == cia::NmtState::kOperational;
    }
    if (up) {
      m.recovering = false;
      m.react = Reaction::kHold;  // holds the measured position until the executor's reset
      m.hold_q = m.q;
      m.react_ns = now;
      bumpCounter(counters_.motors[m.index].recoveries);
      event(CanEventKind::kRecovered, static_cast<uint8_t>(m.cfg->bus), m.index,
            static_cast<uint32_t>(m.prev_cause), 0, now);
      continue;
    }
    if (timed_out) {
      failed = &m;
      cause = kRecoveryTimedOut;
      detail = static_cast<uint32_t>(m.drive);
      break;
    }
    running = true;
  }
  if (failed != nullptr) {
    for (Motor& m : motors_) {
      if (!m.rec_round) continue;
      m.react = Reaction::kNone;  // the fault reaction starts over (recovered ones included)
      if (!m.recovering) continue;
      m.recovering = false;
      if (!m.faulted) {
        m.faulted = true;
        m.cause = m.prev_cause;
        storeRelaxed8(counters_.motors[m.index].fault_cause, static_cast<uint8_t>(m.cause));
      }
    }
    bumpCounter(counters_.recovery_refused);
    recovery_motor_.store(failed->index, std::memory_order_relaxed);
    recovery_cause_.store(cause, std::memory_order_relaxed);
    recovery_detail_.store(detail, std::memory_order_relaxed);
    event(CanEventKind::kRecoveryRefused, static_cast<uint8_t>(failed->cfg->bus), failed->index,
          cause, detail, now);
    // release: the three fields above are visible to recoveryStatus()'s acquire load.
    recovery_state_.store(static_cast<uint8_t>(RecoveryStatus::kRefused),
                          std::memory_order_release);
  } else if (!running) {
    recovery_state_.store(static_cast<uint8_t>(RecoveryStatus::kDone), std::memory_order_release);
  }
}

void CanHal::sendRecovery(Bus& bus, uint8_t bi, Motor& m, int64_t now) noexcept {
  const CanMotorConfig& c = *m.cfg;
  if (c.protocol == CanProtocol::kMit) {
    // "Enter motor mode" every tick until a reply says the motor is enabled (stepRecovery).
    sendFrame(bus, bi, mit::specialFrame(c.id, mit::Special::kEnter), now);
    return;
  }
  const auto node = static_cast<uint8_t>(c.id);
  if (m.nmt != cia::NmtState::kOperational && now >= m.next_resend_ns) {
    sendFrame(bus, bi, cia::nmtFrame(cia::NmtCommand::kStart, node), now);
    m.next_resend_ns = now + kNmtPeriod;
  }
  // The operator asked for it (driftctl reset): the fault reset edge is part of this sequence,
  // and the target is the measured position.
  const uint16_t cw =
      m.have_position ? cia::nextControlword(m.drive, true, m.last_cw) : cia::kCwDisableVoltage;
  m.last_cw = cw;
  bumpCounter(counters_.motors[m.index].commands);
  sendFrame(bus, bi, cia::packRpdo1(node, {cw, m.position_counts}), now);
}

void CanHal::clearFaultFromRT() noexcept {
  if (!fault_latched_) return;
  for (const Motor& m : motors_) {
    if (m.faulted || m.recovering) return;  // not recovered: the fault stays latched
  }
  fault_latched_ = false;
  counters_.fault_latched.store(false, std::memory_order_relaxed);  // relaxed: telemetry flag
  bumpCounter(counters_.recoveries);
  const int64_t now = clock_.nowNs();
  for (Motor& m : motors_) {
    m.react = Reaction::kNone;
    m.last_reply_ns = now;
    m.last_heartbeat_ns = now;
    m.raw_valid = false;
    m.target_valid = false;
  }
  recovery_state_.store(static_cast<uint8_t>(RecoveryStatus::kIdle), std::memory_order_release);
  event(CanEventKind::kFaultCleared, 0, 0xFFFF, 0, 0, now);
}

}  // namespace drift::hal
