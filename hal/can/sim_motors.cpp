#include "hal/can/sim_motors.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "comms/can/bus_error.hpp"

namespace drift::hal {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

namespace {
struct KindName {
  SimFaultKind kind;
  const char* name;
};
constexpr KindName kKinds[] = {
    {SimFaultKind::kLostReplies, "lost_replies"},
    {SimFaultKind::kLateReplies, "late_replies"},
    {SimFaultKind::kWrongId, "wrong_id"},
    {SimFaultKind::kMalformed, "malformed"},
    {SimFaultKind::kMotorError, "motor_error"},
    {SimFaultKind::kSilent, "silent"},
    {SimFaultKind::kErrorWarning, "error_warning"},
    {SimFaultKind::kErrorPassive, "error_passive"},
    {SimFaultKind::kBusOff, "bus_off"},
    {SimFaultKind::kBadPosition, "bad_position"},
    {SimFaultKind::kBadVelocity, "bad_velocity"},
    {SimFaultKind::kSdoAbort, "sdo_abort"},
    {SimFaultKind::kPowerUpFault, "powerup_fault"},
    {SimFaultKind::kTemperature, "temperature"},
    {SimFaultKind::kFrozenPosition, "frozen_position"},
    {SimFaultKind::kStaysDisabled, "stays_disabled"},
};
}  // namespace

const char* toString(SimFaultKind k) {
  for (const auto& kn : kKinds) {
    if (kn.kind == k) return kn.name;
  }
  return "?";
}

bool isBusFault(SimFaultKind k) {
  return k == SimFaultKind::kErrorWarning || k == SimFaultKind::kErrorPassive ||
         k == SimFaultKind::kBusOff;
}

Result<SimFault> parseSimFault(const std::string& spec) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    const size_t c = spec.find(':', start);
    parts.push_back(spec.substr(start, c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  if (parts.size() < 3 || parts.size() > 5) {
    return makeError("fault '" + spec + "': expected kind:target:at_s[:duration_s[:param]]");
  }
  SimFault f;
  bool known = false;
  std::string names;
  for (const auto& kn : kKinds) {
    names += std::string(names.empty() ? "" : ", ") + kn.name;
    if (parts[0] == kn.name) {
      f.kind = kn.kind;
      known = true;
    }
  }
  if (!known)
    return makeError("fault '" + spec + "': unknown kind '" + parts[0] + "' (" + names + ")");
  f.target = parts[1];
  try {
    f.at_s = std::stod(parts[2]);
    if (parts.size() > 3) f.duration_s = std::stod(parts[3]);
    if (parts.size() > 4) f.param = std::stod(parts[4]);
  } catch (const std::exception&) {
    return makeError("fault '" + spec + "': at_s, duration_s and param must be numbers");
  }
  if (f.at_s < 0.0 || f.duration_s < 0.0)
    return makeError("fault '" + spec + "': times must be >= 0");
  return f;
}

SimMotorBank::SimMotorBank(const config::Config& cfg, const CanHalConfig& can, uint32_t bus,
                           std::unique_ptr<cc::CanSocket> endpoint, const cc::Clock& clock,
                           cc::MockBus* bus_control)
    : cfg_(cfg), can_(can), ep_(std::move(endpoint)), clock_(clock), bus_(bus_control) {
  bus_name_ = can_.buses.at(bus).name;
  const auto& sim = cfg_.hal.sim;
  for (const auto& m : can_.motors) {
    if (m.bus != bus) continue;
    Sim s;
    s.cfg = &m;
    s.joint = &cfg_.robot.joints[m.joint_index];
    s.truth.position = sim.initial_position.empty()
                           ? 0.5 * (s.joint->position_min + s.joint->position_max)
                           : sim.initial_position[m.joint_index];
    sims_.push_back(s);
  }
  step_ns_ = std::max<int64_t>(
      1000, static_cast<int64_t>(1e9 / (can_.motor_hz * std::max<uint32_t>(sim.substeps, 1))));
}

bool SimMotorBank::has(uint32_t joint) const {
  return std::any_of(sims_.begin(), sims_.end(),
                     [joint](const Sim& s) { return s.cfg->joint_index == joint; });
}

SimMotorBank::Sim& SimMotorBank::find(uint32_t joint) {
  for (auto& s : sims_) {
    if (s.cfg->joint_index == joint) return s;
  }
  return sims_.front();
}
const SimMotorBank::Sim& SimMotorBank::find(uint32_t joint) const {
  return const_cast<SimMotorBank*>(this)->find(joint);
}

bool SimMotorBank::faultActive(SimFaultKind k, const Sim& s, int64_t now, double* param) const {
  if (epoch_ns_ < 0) return false;
  const double t = static_cast<double>(now - epoch_ns_) * 1e-9;
  for (const auto& f : faults_) {
    if (f.kind != k || f.target != s.cfg->joint) continue;
    if (t >= f.at_s && (f.duration_s <= 0.0 || t < f.at_s + f.duration_s)) {
      if (param != nullptr) *param = f.param;
      return true;
    }
  }
  return false;
}

void SimMotorBank::applyBusFaults(int64_t now) {
  if (epoch_ns_ < 0 || bus_ == nullptr) return;
  const double t = static_cast<double>(now - epoch_ns_) * 1e-9;
  for (auto& f : faults_) {
    if (!isBusFault(f.kind) || f.target != bus_name_) continue;
    if (!f.started && t >= f.at_s) {
      f.started = true;
      if (f.kind == SimFaultKind::kBusOff) {
        bus_->setBusOff(true);
      } else {
        const uint8_t flags = f.kind == SimFaultKind::kErrorPassive ? 0x30 /*RX|TX passive*/
                                                                    : 0x0C /*RX|TX warning*/;
        bus_->inject(
            cc::makeControllerFrame(flags, f.kind == SimFaultKind::kErrorPassive ? 136 : 100, 0));
      }
    }
    if (f.started && !f.ended && f.duration_s > 0.0 && t >= f.at_s + f.duration_s) {
      f.ended = true;
      if (f.kind == SimFaultKind::kBusOff) {
        bus_->setBusOff(false);
      } else {
        bus_->inject(cc::makeControllerFrame(0x40 /*back to error-active*/, 0, 0));
      }
    }
  }
}

double SimMotorBank::motorPosition(const Sim& s) const {
  return s.cfg->direction * s.cfg->gear_ratio * s.truth.position + s.cfg->zero_offset +
         s.encoder_bias;
}

double SimMotorBank::torque(const Sim& s) const {
  const CanMotorConfig& c = *s.cfg;
  const double g = c.gear_ratio;
  if (c.protocol == CanProtocol::kMit) {
    if (!s.enabled || s.limp) return 0.0;
    const double pm = motorPosition(s) - s.zero_shift;
    const double vm = c.direction * g * s.truth.velocity;
    const double tm = std::clamp(s.cmd.kp * (s.cmd.p - pm) + s.cmd.kd * (s.cmd.v - vm) + s.cmd.t,
                                 c.range.t_min, c.range.t_max);
    return c.direction * g * tm;
  }
  switch (s.dsm.state()) {
    case cia::DriveState::kOperationEnabled:
      return s.joint->kp * (s.target - s.truth.position) +
             s.joint->kd * (s.target_velocity - s.truth.velocity);
    case cia::DriveState::kQuickStopActive:
      return -std::max(s.joint->kd, 1.0) * s.truth.velocity;
    default:
      return 0.0;
  }
}

void SimMotorBank::advance(int64_t now) {
  if (sim_ns_ < 0) sim_ns_ = now;
  // A stalled host must not make one service() call integrate for ever: at most 2 s per call.
  const int64_t limit = std::min<int64_t>(now, sim_ns_ + 2'000'000'000LL);
  const double h = static_cast<double>(step_ns_) * 1e-9;
  while (sim_ns_ + step_ns_ <= limit) {
    sim_ns_ += step_ns_;
    for (Sim& s : sims_)
      stepJoint(*s.joint, cfg_.hal.sim, torque(s), h, s.truth);
  }
  if (limit < now) sim_ns_ = now;
}

void SimMotorBank::send(const cc::Frame& f) {
  (void)ep_->send(f);
}

uint32_t SimMotorBank::unusedId(const Sim& s) const {
  std::set<uint32_t> used;
  for (const auto& o : sims_)
    used.insert(o.cfg->id);
  const bool damiao = s.cfg->range.reply == mit::ReplyFormat::kDamiao8;
  for (uint32_t id = damiao ? 15 : 127; id > 0; --id) {
    if (used.count(id) == 0) return id;
  }
  return 0;
}

void SimMotorBank::reply(Sim& s, cc::Frame f, int64_t now) {
  double param = 0.0;
  if (faultActive(SimFaultKind::kSilent, s, now) ||
      faultActive(SimFaultKind::kLostReplies, s, now)) {
    ++s.stats.replies_dropped;
    return;
  }
  if (faultActive(SimFaultKind::kMalformed, s, now)) f.len = 3;
  if (faultActive(SimFaultKind::kWrongId, s, now)) {
    if (s.cfg->protocol == CanProtocol::kMit) {
      const uint8_t wrong = static_cast<uint8_t>(unusedId(s));
      f.data[0] = s.cfg->range.reply == mit::ReplyFormat::kDamiao8
                      ? static_cast<uint8_t>((f.data[0] & 0xF0) | (wrong & 0x0F))
                      : wrong;
    } else {
      f.id = (f.id & 0x780U) | unusedId(s);
    }
  }
  ++s.stats.replies;
  if (faultActive(SimFaultKind::kLateReplies, s, now, &param)) {
    delayed_.push_back({now + static_cast<int64_t>(std::max(param, 0.0) * 1e6), f});
    return;
  }
  send(f);
}

void SimMotorBank::sendMitState(Sim& s, int64_t now) {
  const CanMotorConfig& c = *s.cfg;
  mit::Reply r;
  r.id = static_cast<uint8_t>(c.id);
  r.p = motorPosition(s) - s.zero_shift;
  r.v = c.direction * c.gear_ratio * s.truth.velocity;
  double bad = 0.0;
  if (faultActive(SimFaultKind::kBadPosition, s, now, &bad))
    r.p = c.direction * c.gear_ratio * bad + c.zero_offset;
  if (faultActive(SimFaultKind::kBadVelocity, s, now, &bad)) r.v = c.direction * c.gear_ratio * bad;
  if (faultActive(SimFaultKind::kFrozenPosition, s, now)) {
    if (!s.frozen) s.frozen_p = r.p;
    s.frozen = true;
    r.p = s.frozen_p;
  } else {
    s.frozen = false;
  }
  r.t = c.direction * s.truth.effort / c.gear_ratio;
  r.temperature = 35;
  if (faultActive(SimFaultKind::kTemperature, s, now, &bad))
    r.temperature = static_cast<int16_t>(bad);
  r.temperature2 = 40;
  if (c.range.reply == mit::ReplyFormat::kDamiao8) {
    r.error = s.error != 0 ? s.error : (s.limp ? 0xD : (s.enabled ? 0x1 : 0x0));
  } else {
    r.error = s.error;
  }
  cc::Frame f;
  if (mit::packReply(c.reply_id, r, c.range, f)) reply(s, f, now);
}

void SimMotorBank::handleMit(Sim& s, const cc::Frame& f, int64_t now) {
  if (const auto sp = mit::asSpecial(f)) {
    ++s.stats.specials;
    switch (*sp) {
      case mit::Special::kEnter:
        if (std::any_of(faults_.begin(), faults_.end(), [&s](const SimFault& sf) {
              return sf.kind == SimFaultKind::kStaysDisabled && sf.target == s.cfg->joint;
            })) {
          break;  // firmware refusing motor mode (from power-up on: at_s is not used)
        }
        s.enabled = true;
        s.limp = false;
        s.cmd = {};
        s.last_cmd_ns = now;
        break;
      case mit::Special::kExit:
        s.enabled = false;
        break;
      case mit::Special::kZero:
        s.zero_shift = motorPosition(s);
        break;
      case mit::Special::kClearError:
        s.error = 0;
        break;
    }
    sendMitState(s, now);
    return;
  }
  const auto cmd = mit::unpackCommand(f, s.cfg->range);
  if (!cmd) return;  // firmware ignores frames it cannot parse
  ++s.stats.commands;
  if (cmd->kp > 0.0) s.stiff_seen = true;
  if (s.enabled && s.error == 0) {
    s.cmd = *cmd;
    s.last_cmd_ns = now;
    s.limp = false;
  }
  sendMitState(s, now);
}

void SimMotorBank::onSync(Sim& s, int64_t now) {
  if (s.nmt != cia::NmtState::kOperational) return;
  const CanMotorConfig& c = *s.cfg;
  const double period = s.last_sync_ns > 0 ? static_cast<double>(now - s.last_sync_ns) * 1e-9 : 0.0;
  s.last_sync_ns = now;
  s.dsm.completeFaultReaction();
  const cia::DriveState before = s.dsm.state();
  if (s.rpdo_pending) {
    s.dsm.applyControlword(s.rpdo.controlword);
    if (before == cia::DriveState::kFault && s.dsm.state() != cia::DriveState::kFault) {
      s.error_code = 0;
      ++s.stats.emcy;
      send(cia::packEmcy(static_cast<uint8_t>(c.id), {}));  // error reset
    }
  }
  // Quick stop option code 6 (CiA 402 0x605A): brake on the quick-stop ramp and stay in quick
  // stop active, reporting "target reached" at standstill; the host decides what follows.
  const bool halted =
      s.dsm.state() == cia::DriveState::kQuickStopActive && std::abs(s.truth.velocity) < 1e-2;
  if (s.dsm.enabled()) {
    const double tgt =
        s.rpdo_pending ? c.direction * (s.rpdo.target_position / c.counts_per_rad - c.zero_offset) /
                             c.gear_ratio
                       : s.target;
    if (!s.was_enabled) {
      s.target = s.truth.position;
      s.target_velocity = 0.0;
    }
    s.target_velocity = (s.was_enabled && period > 0.0) ? (tgt - s.target) / period : 0.0;
    s.target = tgt;
    ++s.stats.commands;
    if (std::abs(s.target - s.truth.position) > following_error_) {
      s.dsm.raiseFault();
      ++s.stats.emcy;
      send(cia::packEmcy(static_cast<uint8_t>(c.id), {0x8611, 0x20, {}}));
    }
  }
  s.was_enabled = s.dsm.enabled();
  s.rpdo_pending = false;
  double bad = 0.0;
  double pm = faultActive(SimFaultKind::kBadPosition, s, now, &bad)
                  ? c.direction * c.gear_ratio * bad + c.zero_offset
                  : motorPosition(s);
  if (faultActive(SimFaultKind::kFrozenPosition, s, now)) {
    if (!s.frozen) s.frozen_p = pm;
    s.frozen = true;
    pm = s.frozen_p;
  } else {
    s.frozen = false;
  }
  const cia::Tpdo1 t1{cia::encodeStatusword(s.dsm.state(), false, s.dsm.enabled() || halted),
                      static_cast<int32_t>(std::llround(pm * c.counts_per_rad))};
  const double vm = faultActive(SimFaultKind::kBadVelocity, s, now, &bad)
                        ? c.direction * c.gear_ratio * bad
                        : c.direction * c.gear_ratio * s.truth.velocity;
  const cia::Tpdo2 t2{
      static_cast<int32_t>(std::llround(vm * c.counts_per_rad)),
      static_cast<int16_t>(std::llround(std::clamp(
          1000.0 * c.direction * s.truth.effort / s.joint->effort_max, -32000.0, 32000.0)))};
  reply(s, cia::packTpdo1(static_cast<uint8_t>(c.id), t1), now);
  reply(s, cia::packTpdo2(static_cast<uint8_t>(c.id), t2), now);
}

void SimMotorBank::handleCia(Sim& s, const cc::Frame& f, int64_t now) {
  const auto node = static_cast<uint8_t>(s.cfg->id);
  const uint32_t id = f.rawId();
  if (id == 0x000 && f.len == 2 && (f.data[1] == 0 || f.data[1] == node)) {
    switch (static_cast<cia::NmtCommand>(f.data[0])) {
      case cia::NmtCommand::kStart:
        s.nmt = cia::NmtState::kOperational;
        break;
      case cia::NmtCommand::kStop:
        s.nmt = cia::NmtState::kStopped;
        break;
      case cia::NmtCommand::kPreOperational:
        s.nmt = cia::NmtState::kPreOperational;
        break;
      case cia::NmtCommand::kResetNode:
      case cia::NmtCommand::kResetCommunication:
        s.booted = false;
        s.dsm = cia::DriveStateMachine{};
        s.mode = 0;
        break;
    }
    return;
  }
  if (id == cia::kCobSync && f.len == 0) {
    onSync(s, now);
    return;
  }
  if (id == cia::cobRpdo1(node)) {
    if (const auto p = cia::parseRpdo1(f); p && s.nmt == cia::NmtState::kOperational) {
      s.rpdo = *p;
      s.rpdo_pending = true;
    }
    return;
  }
  if (id == cia::cobSdoRx(node)) {
    uint16_t index = 0;
    uint8_t sub = 0;
    if (cia::isSdoRead(f, &index, &sub)) {
      if (index == cia::kErrorCode && sub == 0) {
        send(cia::packSdoReadResponse(node, index, 0, s.error_code, 2));
      } else {
        send(cia::packSdoAbort(node, index, sub, 0x06020000));  // no such object
      }
      return;
    }
    const auto w = cia::parseSdoWrite(f);
    if (!w) return;
    double code = 0.0;
    if (w->index == cia::kModesOfOperation && w->subindex == 0 &&
        faultActive(SimFaultKind::kSdoAbort, s, now, &code)) {
      send(cia::packSdoAbort(node, w->index, 0, static_cast<uint32_t>(code)));
    } else if (w->index == cia::kModesOfOperation && w->subindex == 0) {
      if (w->value == cia::kModeCsp) {
        s.mode = cia::kModeCsp;
        send(cia::packSdoWriteAck(node, w->index, 0));
      } else {
        send(cia::packSdoAbort(node, w->index, 0, 0x06090030));  // value range exceeded
      }
    } else {
      send(cia::packSdoAbort(node, w->index, w->subindex, 0x06020000));  // no such object
    }
  }
}

void SimMotorBank::handleFrame(const cc::Frame& f, int64_t now) {
  if (f.isError() || f.isExtended() || f.isRemote()) return;
  for (Sim& s : sims_) {
    if (s.cfg->protocol == CanProtocol::kMit) {
      if (f.rawId() == s.cfg->id) {
        if (first_command_ns_ < 0 && !mit::asSpecial(f)) first_command_ns_ = now;
        handleMit(s, f, now);
      }
    } else {
      if (f.rawId() == cia::kCobSync && first_command_ns_ < 0 && s.dsm.enabled()) {
        first_command_ns_ = now;
      }
      handleCia(s, f, now);
    }
  }
}

void SimMotorBank::service() {
  const int64_t now = clock_.nowNs();
  advance(now);
  applyBusFaults(now);
  for (Sim& s : sims_) {
    double param = 0.0;
    if (s.cfg->protocol == CanProtocol::kMit) {
      if (s.enabled && !s.limp && now - s.last_cmd_ns > watchdog_ns_) {
        s.limp = true;
        ++s.stats.watchdog_trips;
        if (!s.stiff_seen) ++s.stats.startup_watchdog_trips;
      }
      if (s.error == 0 && faultActive(SimFaultKind::kMotorError, s, now, &param)) {
        s.error = static_cast<uint8_t>(
            param > 0.0 ? param : (s.cfg->range.reply == mit::ReplyFormat::kDamiao8 ? 0xA : 2));
        s.limp = true;
      }
      if (faultActive(SimFaultKind::kSilent, s, now)) s.limp = true;
      continue;
    }
    const auto node = static_cast<uint8_t>(s.cfg->id);
    if (!s.booted) {
      s.booted = true;
      s.dsm.powerUp();
      for (const auto& pf : faults_) {
        if (pf.kind != SimFaultKind::kPowerUpFault || pf.target != s.cfg->joint) continue;
        s.error_code = static_cast<uint16_t>(pf.param > 0.0 ? pf.param : 0x2310);
        s.dsm.raiseFault();
        s.dsm.completeFaultReaction();
      }
      s.nmt = cia::NmtState::kPreOperational;
      send(cia::heartbeatFrame(node, cia::NmtState::kBootUp));
      s.next_heartbeat_ns = now;
    }
    if (faultActive(SimFaultKind::kMotorError, s, now, &param) &&
        s.dsm.state() != cia::DriveState::kFault &&
        s.dsm.state() != cia::DriveState::kFaultReactionActive && s.error == 0) {
      s.error = 1;  // one injected fault per window; cleared when the window ends
      s.error_code = static_cast<uint16_t>(param > 0.0 ? param : 0x2310);
      s.dsm.raiseFault();
      ++s.stats.emcy;
      send(cia::packEmcy(node, {static_cast<uint16_t>(param > 0.0 ? param : 0x2310), 0x03, {}}));
    } else if (!faultActive(SimFaultKind::kMotorError, s, now)) {
      s.error = 0;
    }
    const bool silent = faultActive(SimFaultKind::kSilent, s, now);
    if (!silent && now >= s.next_heartbeat_ns) {
      send(cia::heartbeatFrame(node, s.nmt));
      s.next_heartbeat_ns = now + 100'000'000;
    }
  }
  cc::Frame f;
  for (int i = 0; i < 4096; ++i) {
    const cc::IoStatus st = ep_->receive(f);
    if (st != cc::IoStatus::kOk) break;
    handleFrame(f, now);
  }
  while (!delayed_.empty() && delayed_.front().due_ns <= now) {
    send(delayed_.front().frame);
    delayed_.pop_front();
  }
}

}  // namespace drift::hal
