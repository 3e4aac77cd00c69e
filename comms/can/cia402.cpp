#include "comms/can/cia402.hpp"

namespace drift::comms::can::cia402 {

namespace {
void putLe16(uint8_t* d, uint16_t v) noexcept {
  d[0] = static_cast<uint8_t>(v & 0xFF);
  d[1] = static_cast<uint8_t>(v >> 8);
}
void putLe32(uint8_t* d, uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i)
    d[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFF);
}
uint16_t le16(const uint8_t* d) noexcept {
  return static_cast<uint16_t>(d[0] | (uint16_t{d[1]} << 8));
}
uint32_t le32(const uint8_t* d) noexcept {
  return uint32_t{d[0]} | (uint32_t{d[1]} << 8) | (uint32_t{d[2]} << 16) | (uint32_t{d[3]} << 24);
}
bool plainSff(const Frame& f) noexcept {
  return !f.isError() && !f.isRemote() && !f.isExtended() && !f.fd;
}
Frame frame(uint32_t id, uint8_t len) noexcept {
  Frame f;
  f.id = id;
  f.len = len;
  return f;
}
}  // namespace

const char* toString(NmtState s) noexcept {
  switch (s) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "?";
}

Frame nmtFrame(NmtCommand cmd, uint8_t node) noexcept {
  Frame f = frame(0x000, 2);
  f.data[0] = static_cast<uint8_t>(cmd);
  f.data[1] = node;
  return f;
}

Frame syncFrame() noexcept {
  return frame(kCobSync, 0);
}

Frame heartbeatFrame(uint8_t node, NmtState s) noexcept {
  Frame f = frame(cobHeartbeat(node), 1);
  f.data[0] = static_cast<uint8_t>(s);
  return f;
}

std::optional<NmtState> parseHeartbeat(const Frame& f, uint8_t node) noexcept {
  if (!plainSff(f) || f.rawId() != cobHeartbeat(node) || f.len != 1) return std::nullopt;
  switch (f.data[0] & 0x7F) {
    case 0x00:
      return NmtState::kBootUp;
    case 0x04:
      return NmtState::kStopped;
    case 0x05:
      return NmtState::kOperational;
    case 0x7F:
      return NmtState::kPreOperational;
    default:
      return std::nullopt;
  }
}

Frame packRpdo1(uint8_t node, const Rpdo1& p) noexcept {
  Frame f = frame(cobRpdo1(node), 6);
  putLe16(&f.data[0], p.controlword);
  putLe32(&f.data[2], static_cast<uint32_t>(p.target_position));
  return f;
}
Frame packTpdo1(uint8_t node, const Tpdo1& p) noexcept {
  Frame f = frame(cobTpdo1(node), 6);
  putLe16(&f.data[0], p.statusword);
  putLe32(&f.data[2], static_cast<uint32_t>(p.position));
  return f;
}
Frame packTpdo2(uint8_t node, const Tpdo2& p) noexcept {
  Frame f = frame(cobTpdo2(node), 6);
  putLe32(&f.data[0], static_cast<uint32_t>(p.velocity));
  putLe16(&f.data[4], static_cast<uint16_t>(p.torque_permille));
  return f;
}
std::optional<Rpdo1> parseRpdo1(const Frame& f) noexcept {
  if (!plainSff(f) || f.len != 6) return std::nullopt;
  return Rpdo1{le16(&f.data[0]), static_cast<int32_t>(le32(&f.data[2]))};
}
std::optional<Tpdo1> parseTpdo1(const Frame& f) noexcept {
  if (!plainSff(f) || f.len != 6) return std::nullopt;
  return Tpdo1{le16(&f.data[0]), static_cast<int32_t>(le32(&f.data[2]))};
}
std::optional<Tpdo2> parseTpdo2(const Frame& f) noexcept {
  if (!plainSff(f) || f.len != 6) return std::nullopt;
  return Tpdo2{static_cast<int32_t>(le32(&f.data[0])), static_cast<int16_t>(le16(&f.data[4]))};
}

Frame packSdoWrite(uint8_t node, const SdoWrite& w) noexcept {
  Frame f = frame(cobSdoRx(node), 8);
  // Expedited download, size indicated: ccs=1, n = 4 - size unused bytes, e=1, s=1.
  const uint8_t n = static_cast<uint8_t>(4 - (w.size == 1 || w.size == 2 ? w.size : 4));
  f.data[0] = static_cast<uint8_t>(0x23 | (n << 2));
  putLe16(&f.data[1], w.index);
  f.data[3] = w.subindex;
  putLe32(&f.data[4], w.value);
  return f;
}

std::optional<SdoWrite> parseSdoWrite(const Frame& f) noexcept {
  if (!plainSff(f) || f.len != 8 || (f.data[0] & 0xE3) != 0x23) return std::nullopt;
  SdoWrite w;
  w.size = static_cast<uint8_t>(4 - ((f.data[0] >> 2) & 0x3));
  w.index = le16(&f.data[1]);
  w.subindex = f.data[3];
  w.value = le32(&f.data[4]);
  if (w.size < 4) w.value &= (1U << (8 * w.size)) - 1U;
  return w;
}

Frame packSdoWriteAck(uint8_t node, uint16_t index, uint8_t sub) noexcept {
  Frame f = frame(cobSdoTx(node), 8);
  f.data[0] = 0x60;
  putLe16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

const char* sdoAbortText(uint32_t code) noexcept {
  switch (code) {
    case 0x05030000:
      return "toggle bit not alternated";
    case 0x05040000:
      return "SDO protocol timed out";
    case 0x05040001:
      return "command specifier not valid or unknown";
    case 0x05040005:
      return "out of memory";
    case 0x06010000:
      return "unsupported access to an object";
    case 0x06010001:
      return "attempt to read a write only object";
    case 0x06010002:
      return "attempt to write a read only object";
    case 0x06020000:
      return "object does not exist in the object dictionary";
    case 0x06040041:
      return "object cannot be mapped to the PDO";
    case 0x06040042:
      return "the number and length of the objects to be mapped would exceed the PDO length";
    case 0x06040043:
      return "general parameter incompatibility";
    case 0x06040047:
      return "general internal incompatibility in the device";
    case 0x06060000:
      return "access failed due to a hardware error";
    case 0x06070010:
      return "data type does not match, length of service parameter does not match";
    case 0x06070012:
      return "data type does not match, length of service parameter too high";
    case 0x06070013:
      return "data type does not match, length of service parameter too low";
    case 0x06090011:
      return "sub-index does not exist";
    case 0x06090030:
      return "invalid value for parameter (value range of parameter exceeded)";
    case 0x06090031:
      return "value of parameter written too high";
    case 0x06090032:
      return "value of parameter written too low";
    case 0x06090036:
      return "maximum value is less than minimum value";
    case 0x060A0023:
      return "resource not available: SDO connection";
    case 0x08000000:
      return "general error";
    case 0x08000020:
      return "data cannot be transferred or stored to the application";
    case 0x08000021:
      return "data cannot be transferred or stored because of local control";
    case 0x08000022:
      return "data cannot be transferred or stored because of the present device state";
    case 0x08000023:
      return "object dictionary dynamic generation fails or no object dictionary is present";
    case 0x08000024:
      return "no data available";
    default:
      return "unknown abort code";
  }
}

Frame packSdoAbort(uint8_t node, uint16_t index, uint8_t sub, uint32_t code) noexcept {
  Frame f = frame(cobSdoTx(node), 8);
  f.data[0] = 0x80;
  putLe16(&f.data[1], index);
  f.data[3] = sub;
  putLe32(&f.data[4], code);
  return f;
}

std::optional<bool> parseSdoResponse(const Frame& f, uint16_t index, uint8_t sub,
                                     uint32_t* abort) noexcept {
  if (!plainSff(f) || f.len != 8 || le16(&f.data[1]) != index || f.data[3] != sub) {
    return std::nullopt;
  }
  if (f.data[0] == 0x60) return true;
  if (f.data[0] == 0x80) {
    if (abort != nullptr) *abort = le32(&f.data[4]);
    return false;
  }
  return std::nullopt;
}

Frame packSdoRead(uint8_t node, uint16_t index, uint8_t sub) noexcept {
  Frame f = frame(cobSdoRx(node), 8);
  f.data[0] = 0x40;  // initiate upload request
  putLe16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

Frame packSdoReadResponse(uint8_t node, uint16_t index, uint8_t sub, uint32_t value,
                          uint8_t size) noexcept {
  Frame f = frame(cobSdoTx(node), 8);
  const uint8_t n = size == 1 || size == 2 ? size : 4;
  // 0x43 / 0x4B / 0x4F: expedited, size indicated, 4 - n unused bytes (CiA 301 7.2.4.3.3).
  f.data[0] = static_cast<uint8_t>(0x43 | ((4 - n) << 2));
  putLe16(&f.data[1], index);
  f.data[3] = sub;
  putLe32(&f.data[4], n == 4 ? value : value & ((1U << (8 * n)) - 1U));
  return f;
}

std::optional<bool> parseSdoUpload(const Frame& f, uint16_t index, uint8_t sub, uint32_t* value,
                                   uint32_t* abort) noexcept {
  if (!plainSff(f) || f.len != 8 || le16(&f.data[1]) != index || f.data[3] != sub) {
    return std::nullopt;
  }
  if (f.data[0] == 0x80) {
    if (abort != nullptr) *abort = le32(&f.data[4]);
    return false;
  }
  if ((f.data[0] & 0xE3) != 0x43) return std::nullopt;  // not an expedited, sized upload
  const uint32_t n = 4U - ((f.data[0] >> 2) & 0x3U);
  const uint32_t v = le32(&f.data[4]);
  if (value != nullptr) *value = n == 4 ? v : v & ((1U << (8 * n)) - 1U);
  return true;
}

bool isSdoRead(const Frame& f, uint16_t* index, uint8_t* sub) noexcept {
  if (!plainSff(f) || f.len != 8 || f.data[0] != 0x40) return false;
  *index = le16(&f.data[1]);
  *sub = f.data[3];
  return true;
}

Frame packEmcy(uint8_t node, const Emcy& e) noexcept {
  Frame f = frame(cobEmcy(node), 8);
  putLe16(&f.data[0], e.code);
  f.data[2] = e.error_register;
  for (int i = 0; i < 5; ++i)
    f.data[static_cast<size_t>(3 + i)] = e.vendor[i];
  return f;
}

std::optional<Emcy> parseEmcy(const Frame& f) noexcept {
  if (!plainSff(f) || f.len != 8) return std::nullopt;
  Emcy e;
  e.code = le16(&f.data[0]);
  e.error_register = f.data[2];
  for (int i = 0; i < 5; ++i)
    e.vendor[i] = f.data[static_cast<size_t>(3 + i)];
  return e;
}

const char* emcyText(uint16_t code) noexcept {
  switch (code) {
    case 0x0000:
      return "error reset / no error";
    case 0x2310:
      return "continuous overcurrent";
    case 0x2320:
      return "short circuit";
    case 0x3210:
      return "DC link overvoltage";
    case 0x3220:
      return "DC link undervoltage";
    case 0x4210:
      return "excess device temperature";
    case 0x7305:
      return "position sensor fault";
    case 0x8110:
      return "CAN overrun";
    case 0x8120:
      return "CAN error passive";
    case 0x8130:
      return "life guard / heartbeat error";
    case 0x8140:
      return "recovered from bus-off";
    case 0x8250:
      return "RPDO timeout";
    case 0x8611:
      return "following error";
    default:
      break;
  }
  switch (code & 0xF000) {
    case 0x1000:
      return "generic error";
    case 0x2000:
      return "current";
    case 0x3000:
      return "voltage";
    case 0x4000:
      return "temperature";
    case 0x5000:
      return "device hardware";
    case 0x6000:
      return "device software";
    case 0x7000:
      return "additional modules";
    case 0x8000:
      return "monitoring";
    case 0x9000:
      return "external error";
    case 0xF000:
      return "device specific";
    default:
      return "unknown";
  }
}

const char* toString(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case DriveState::kSwitchOnDisabled:
      return "switch on disabled";
    case DriveState::kReadyToSwitchOn:
      return "ready to switch on";
    case DriveState::kSwitchedOn:
      return "switched on";
    case DriveState::kOperationEnabled:
      return "operation enabled";
    case DriveState::kQuickStopActive:
      return "quick stop active";
    case DriveState::kFaultReactionActive:
      return "fault reaction active";
    case DriveState::kFault:
      return "fault";
  }
  return "?";
}

DriveState decodeStatusword(uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return DriveState::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return DriveState::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return DriveState::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return DriveState::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return DriveState::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return DriveState::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return DriveState::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return DriveState::kFault;
  // Remaining patterns are not defined by CiA 402; treat them as a fault so nobody drives on.
  return DriveState::kFault;
}

uint16_t encodeStatusword(DriveState s, bool warning, bool target_reached) noexcept {
  uint16_t sw = 0;
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      sw = 0x0000;
      break;
    case DriveState::kSwitchOnDisabled:
      sw = 0x0040;
      break;
    case DriveState::kReadyToSwitchOn:
      sw = 0x0031;
      break;  // bit 4: voltage enabled
    case DriveState::kSwitchedOn:
      sw = 0x0033;
      break;
    case DriveState::kOperationEnabled:
      sw = 0x0037;
      break;
    case DriveState::kQuickStopActive:
      sw = 0x0017;
      break;
    case DriveState::kFaultReactionActive:
      sw = 0x001F;
      break;
    case DriveState::kFault:
      sw = 0x0008;
      break;
  }
  if (warning) sw |= kSwWarning;
  if (target_reached) sw |= kSwTargetReached;
  return sw;
}

void DriveStateMachine::powerUp() noexcept {
  if (state_ == DriveState::kNotReadyToSwitchOn) state_ = DriveState::kSwitchOnDisabled;
}

void DriveStateMachine::raiseFault() noexcept {
  if (state_ != DriveState::kFault) state_ = DriveState::kFaultReactionActive;
}

void DriveStateMachine::completeFaultReaction() noexcept {
  if (state_ == DriveState::kFaultReactionActive) state_ = DriveState::kFault;
}

void DriveStateMachine::applyControlword(uint16_t cw) noexcept {
  const bool reset_edge = (cw & 0x80) != 0 && (last_cw_ & 0x80) == 0;
  last_cw_ = cw;
  if (state_ == DriveState::kFault) {
    if (reset_edge) state_ = DriveState::kSwitchOnDisabled;  // transition 15
    return;
  }
  if (state_ == DriveState::kFaultReactionActive || state_ == DriveState::kNotReadyToSwitchOn) {
    return;  // automatic transitions only
  }
  if ((cw & 0x80) != 0) return;  // fault reset bit set outside Fault: no other command applies
  const bool disable_voltage = (cw & 0x02) == 0;
  const bool quick_stop = (cw & 0x06) == 0x02;
  const bool shutdown = (cw & 0x07) == 0x06;
  const bool switch_on = (cw & 0x0F) == 0x07;
  const bool enable = (cw & 0x0F) == 0x0F;
  switch (state_) {
    case DriveState::kSwitchOnDisabled:
      if (shutdown) state_ = DriveState::kReadyToSwitchOn;  // 2
      break;
    case DriveState::kReadyToSwitchOn:
      if (disable_voltage || quick_stop)
        state_ = DriveState::kSwitchOnDisabled;  // 7
      else if (switch_on)
        state_ = DriveState::kSwitchedOn;  // 3
      else if (enable)
        state_ = DriveState::kOperationEnabled;  // 3 + 4
      break;
    case DriveState::kSwitchedOn:
      if (disable_voltage || quick_stop)
        state_ = DriveState::kSwitchOnDisabled;  // 10
      else if (shutdown)
        state_ = DriveState::kReadyToSwitchOn;  // 6
      else if (enable)
        state_ = DriveState::kOperationEnabled;  // 4
      break;
    case DriveState::kOperationEnabled:
      if (disable_voltage)
        state_ = DriveState::kSwitchOnDisabled;  // 9
      else if (quick_stop)
        state_ = DriveState::kQuickStopActive;  // 11
      else if (shutdown)
        state_ = DriveState::kReadyToSwitchOn;  // 8
      else if (switch_on)
        state_ = DriveState::kSwitchedOn;  // 5
      break;
    case DriveState::kQuickStopActive:
      if (disable_voltage)
        state_ = DriveState::kSwitchOnDisabled;  // 12
      else if (enable)
        state_ = DriveState::kOperationEnabled;  // 16
      break;
    default:
      break;
  }
}

uint16_t nextControlword(DriveState s, bool want_enabled, uint16_t prev) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return kCwDisableVoltage;
    case DriveState::kSwitchOnDisabled:
      return want_enabled ? kCwShutdown : kCwDisableVoltage;
    case DriveState::kReadyToSwitchOn:
      return want_enabled ? kCwSwitchOn : kCwShutdown;
    case DriveState::kSwitchedOn:
      return want_enabled ? kCwEnableOperation : kCwShutdown;
    case DriveState::kOperationEnabled:
      return want_enabled ? kCwEnableOperation : kCwShutdown;
    case DriveState::kQuickStopActive:
      return kCwDisableVoltage;
    case DriveState::kFaultReactionActive:
      return kCwDisableVoltage;
    case DriveState::kFault:
      if (!want_enabled) return kCwDisableVoltage;
      return (prev & kCwFaultReset) != 0 ? kCwDisableVoltage : kCwFaultReset;
  }
  return kCwDisableVoltage;
}

}  // namespace drift::comms::can::cia402
