// CanHal's log text: the names of the fault causes and the one line per event that the logger
// thread (and flushLog()) turn the RT path's events into. Non-RT.
#include <cstring>
#include <sstream>

#include "comms/can/mit_codec.hpp"
#include "hal/can/can_hal.hpp"

namespace drift::hal {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

const char* toString(CanFaultCause c) {
  switch (c) {
    case CanFaultCause::kNone:
      return "none";
    case CanFaultCause::kReplyTimeout:
      return "reply timeout";
    case CanFaultCause::kMalformedReply:
      return "malformed reply";
    case CanFaultCause::kMotorError:
      return "motor error";
    case CanFaultCause::kBusOff:
      return "bus-off";
    case CanFaultCause::kErrorPassive:
      return "bus error-passive";
    case CanFaultCause::kNonFiniteCommand:
      return "non-finite command";
    case CanFaultCause::kDriveFault:
      return "drive fault";
    case CanFaultCause::kEmcy:
      return "emergency message";
    case CanFaultCause::kHeartbeatTimeout:
      return "heartbeat timeout";
    case CanFaultCause::kNmtState:
      return "node left operational";
    case CanFaultCause::kFeedbackPosition:
      return "implausible position";
    case CanFaultCause::kFeedbackVelocity:
      return "implausible velocity";
    case CanFaultCause::kFeedbackJump:
      return "implausible position jump";
    case CanFaultCause::kFeedbackNonFinite:
      return "non-finite feedback";
    case CanFaultCause::kOverTemperature:
      return "over-temperature";
    case CanFaultCause::kMotorDisabled:
      return "motor disabled";
    case CanFaultCause::kStuckEncoder:
      return "stuck encoder";
  }
  return "?";
}

std::string CanHal::describeMotor(const Motor& m) const {
  const CanMotorConfig& c = *m.cfg;
  std::ostringstream os;
  os << "motor '" << c.joint << "' (" << can_.buses[c.bus].name << " "
     << (c.protocol == CanProtocol::kMit ? "id " : "node ") << c.id << ", " << toString(c.protocol);
  if (!c.model.empty()) os << " " << c.model;
  os << ")";
  return os.str();
}

std::string CanHal::describeFeedback(const Motor& m, CanFaultCause cause, double value) const {
  const config::JointConfig& j = *m.joint;
  const FeedbackLimits& fb = can_.feedback;
  std::ostringstream os;
  os.setf(std::ios::fixed | std::ios::showpos);
  os.precision(3);
  switch (cause) {
    case CanFaultCause::kFeedbackPosition:
      os << "joint '" << j.name << "' reported position " << value << " rad, outside ["
         << j.position_min << ", " << j.position_max << "] by more than " << std::noshowpos
         << fb.position_margin << " rad";
      break;
    case CanFaultCause::kFeedbackVelocity:
      os << "joint '" << j.name << "' reported velocity " << value << " rad/s, beyond "
         << std::noshowpos << m.v_limit << " rad/s"
         << (m.cfg->protocol == CanProtocol::kMit
                 ? " (the end of the " + m.cfg->model + " velocity range)"
                 : std::string(" (feedback.velocity_factor x velocity_limit)"));
      break;
    case CanFaultCause::kFeedbackJump:
      os << "joint '" << j.name << "' position jumped by " << value << " rad between two replies";
      break;
    default:
      os << "joint '" << j.name << "' reported a non-finite value";
  }
  return os.str();
}

std::string CanHal::formatEvent(const CanEvent& e) const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  const std::string bus = e.bus < can_.buses.size() ? can_.buses[e.bus].name : "?";
  const Motor* m = e.motor < motors_.size() ? &motors_[e.motor] : nullptr;
  os << "can: ";
  switch (e.kind) {
    case CanEventKind::kMotorFault: {
      const auto cause = static_cast<CanFaultCause>(e.a);
      os << "FAULT " << (m ? describeMotor(*m) : "motor ?") << ": " << toString(cause);
      switch (cause) {
        case CanFaultCause::kReplyTimeout:
          os << ": no reply for " << e.b / 1000.0 << " ms (limit "
             << (m ? m->cfg->reply_timeout_s * 1e3 : 0.0) << " ms)";
          break;
        case CanFaultCause::kMalformedReply:
          os << ": payload of " << e.b << " bytes";
          break;
        case CanFaultCause::kMotorError: {
          const char* t = m ? mit::errorText(m->cfg->range.reply, static_cast<uint8_t>(e.b)) : "";
          os << ": code 0x" << std::hex << e.b << std::dec << " (" << t << ")";
          break;
        }
        case CanFaultCause::kBusOff:
        case CanFaultCause::kErrorPassive:
          os << " on bus " << bus << " (" << can_.buses[e.bus].interface << ")";
          break;
        case CanFaultCause::kDriveFault:
          os << ": statusword 0x" << std::hex << e.b << std::dec << " ("
             << cia::toString(cia::decodeStatusword(static_cast<uint16_t>(e.b))) << ")";
          break;
        case CanFaultCause::kEmcy:
          os << ": code 0x" << std::hex << e.b << std::dec << " ("
             << cia::emcyText(static_cast<uint16_t>(e.b)) << ")";
          break;
        case CanFaultCause::kHeartbeatTimeout:
          os << ": none for " << e.b / 1000.0 << " ms (limit "
             << (m ? m->cfg->heartbeat_timeout_s * 1e3 : 0.0) << " ms)";
          break;
        case CanFaultCause::kNmtState:
          os << ": NMT state " << cia::toString(static_cast<cia::NmtState>(e.b));
          break;
        case CanFaultCause::kOverTemperature:
          os << ": reported " << e.b << " degC (fault at " << (m ? m->cfg->range.temp_fault_c : 0.0)
             << " degC, model " << (m ? m->cfg->model : std::string("?")) << ")";
          break;
        case CanFaultCause::kMotorDisabled:
          os << ": the reply says 'disabled' (Damiao status 0x0) while enabled";
          break;
        case CanFaultCause::kStuckEncoder:
          os << ": position replies unchanged for " << e.b / 1000.0
             << " ms while the command moved more than " << can_.stuck_encoder.motion << " rad";
          break;
        case CanFaultCause::kFeedbackPosition:
        case CanFaultCause::kFeedbackVelocity:
        case CanFaultCause::kFeedbackJump:
        case CanFaultCause::kFeedbackNonFinite: {
          float v = 0.0F;
          std::memcpy(&v, &e.b, sizeof v);
          if (m) os << ": " << describeFeedback(*m, cause, v);
          break;
        }
        default:
          break;
      }
      os << "; safe state: " << toString(can_.fault_state);
      break;
    }
    case CanEventKind::kUnknownId:
      os << "bus " << bus << ": frame with unknown id 0x" << std::hex << e.a << std::dec
         << " (wrong motor id?), " << (e.b & 0xFFFF) << " so far";
      break;
    case CanEventKind::kMalformed: {
      const uint32_t n = e.b >> 8;
      os << "bus " << bus << ": malformed frame id 0x" << std::hex << e.a << std::dec << " length "
         << (e.b & 0xFF) << (m ? " from " + describeMotor(*m) : std::string()) << ", " << n
         << (n == 1 ? " so far" : " so far (logged at 1, 2, 4, 8, ...)");
      break;
    }
    case CanEventKind::kIoError:
      os << "bus " << bus << " ("
         << can_.buses[e.bus].interface << "): " << (e.b == 0 ? "send" : "receive")
         << " failed: " << cc::toString(static_cast<cc::IoStatus>(e.a)) << "; further "
         << (e.b == 0 ? "send errors are counted (tx_errors)"
                      : "receive errors are counted (rx_errors)")
         << ", not logged";
      break;
    case CanEventKind::kUnknownMitId: {
      const uint32_t pid = e.b >> 16;
      os << "bus " << bus << ": MIT reply on id 0x" << std::hex << e.a << " names motor ";
      if (pid == 0xFFFF) {
        os << "?";
      } else {
        os << "0x" << pid;
      }
      os << std::dec << ", which no configured motor on that reply id has (wrong motor id?), "
         << (e.b & 0xFFFF) << " so far";
      break;
    }
    case CanEventKind::kBusState:
      os << "bus " << bus << " (" << can_.buses[e.bus].interface << ") is now "
         << cc::toString(static_cast<cc::BusState>(e.a)) << " (tx errors " << (e.b >> 8)
         << ", rx errors " << (e.b & 0xFF) << ")";
      break;
    case CanEventKind::kBusRestarted:
      os << "bus " << bus << ": controller restarted; "
         << (e.b == 1
                 ? std::string("faults stay latched (bus_off_recovery: latch)")
                 : "re-enabling " + std::to_string(e.a) + " motors (bus_off_recovery: restart)");
      break;
    case CanEventKind::kMissedReplies:
      os << (m ? describeMotor(*m) : "motor ?") << ": " << e.a << " ticks without reply";
      break;
    case CanEventKind::kTxDropped:
      os << "bus " << bus << ": TX queue full (ENOBUFS), " << e.a << " frames dropped so far";
      break;
    case CanEventKind::kTempWarning:
      os << "WARNING " << (m ? describeMotor(*m) : "motor ?") << ": temperature " << e.a
         << " degC reached temp_warn_c " << (m ? m->cfg->range.temp_warn_c : 0.0)
         << " degC (faults at " << (m ? m->cfg->range.temp_fault_c : 0.0) << " degC)";
      break;
    case CanEventKind::kQuickStopEnded: {
      const std::string next = (e.a & 2U) != 0 ? "holding the measured position"
                               : m && m->cfg->protocol == CanProtocol::kCia402 ? "disable voltage"
                                                                               : "damp";
      os << (m ? describeMotor(*m) : "motor ?") << ": "
         << (m && m->cfg->protocol == CanProtocol::kCia402 ? "quick stop" : "damped stop")
         << ((e.a & 1U) == 0 ? " reached standstill after " : " timed out after ") << e.b / 1000.0
         << " ms; then " << next << " (fault_state " << toString(can_.fault_state) << ")";
      break;
    }
    case CanEventKind::kRecovering:
      os << (m ? describeMotor(*m) : "motor ?") << ": reset: re-running its bring-up ("
         << (m && m->cfg->protocol == CanProtocol::kMit ? "enter motor mode"
                                                        : "NMT start, fault reset, enable")
         << ")";
      break;
    case CanEventKind::kRecovered:
      os << (m ? describeMotor(*m) : "motor ?") << ": recovered from "
         << toString(static_cast<CanFaultCause>(e.a)) << "; holding its measured position";
      break;
    case CanEventKind::kRecoveryRefused:
      os << (m ? describeMotor(*m) : "motor ?") << ": reset refused: "
         << (e.a == 0xFF ? std::string("bring-up did not complete in time")
                         : toString(static_cast<CanFaultCause>(e.a)));
      break;
    case CanEventKind::kFaultCleared:
      os << "fault cleared by the executor's reset: every motor active";
      break;
    case CanEventKind::kMotorRecovered:
      os << (m ? describeMotor(*m) : "motor ?") << ": bus-off fault cleared after restart";
      break;
  }
  return os.str();
}

}  // namespace drift::hal
