#pragma once
// CANopen (CiA 301) services and the CiA 402 drive profile in cyclic synchronous position
// (CSP, mode 8) as used by the CAN HAL and the simulated drive. Pure functions, RT-safe.
//
// COB-IDs (node id n = 1..127, standard 11-bit ids):
//   NMT 0x000 [cmd, n]     SYNC 0x080 (no data)   EMCY 0x080+n [code LE16, register, 5 vendor]
//   RPDO1 0x200+n  [controlword LE16, target position LE32]                (6 bytes)
//   TPDO1 0x180+n  [statusword LE16, position actual LE32]                 (6 bytes)
//   TPDO2 0x280+n  [velocity actual LE32, torque actual LE16 (per mille)]  (6 bytes)
//   SDO   0x600+n request / 0x580+n response (expedited, used for 0x6060 modes of operation)
//   Heartbeat 0x700+n [NMT state]
// Positions are drive counts (int32), velocities counts/s.

#include <cstdint>
#include <optional>

#include "comms/can/frame.hpp"

namespace drift::comms::can::cia402 {

// --- NMT / heartbeat (CiA 301) ---
enum class NmtCommand : uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
enum class NmtState : uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
const char* toString(NmtState s) noexcept;

Frame nmtFrame(NmtCommand cmd, uint8_t node) noexcept;  // node 0 = all nodes
Frame syncFrame() noexcept;
Frame heartbeatFrame(uint8_t node, NmtState s) noexcept;
std::optional<NmtState> parseHeartbeat(const Frame& f, uint8_t node) noexcept;

// --- Object ids of a node ---
inline constexpr uint32_t kCobSync = 0x080;
inline uint32_t cobEmcy(uint8_t n) {
  return 0x080U + n;
}
inline uint32_t cobTpdo1(uint8_t n) {
  return 0x180U + n;
}
inline uint32_t cobTpdo2(uint8_t n) {
  return 0x280U + n;
}
inline uint32_t cobRpdo1(uint8_t n) {
  return 0x200U + n;
}
inline uint32_t cobSdoTx(uint8_t n) {
  return 0x580U + n;
}  // server -> client (response)
inline uint32_t cobSdoRx(uint8_t n) {
  return 0x600U + n;
}  // client -> server (request)
inline uint32_t cobHeartbeat(uint8_t n) {
  return 0x700U + n;
}

// --- PDOs ---
struct Rpdo1 {
  uint16_t controlword = 0;
  int32_t target_position = 0;
};
struct Tpdo1 {
  uint16_t statusword = 0;
  int32_t position = 0;
};
struct Tpdo2 {
  int32_t velocity = 0;
  int16_t torque_permille = 0;  // of rated torque
};
Frame packRpdo1(uint8_t node, const Rpdo1& p) noexcept;
Frame packTpdo1(uint8_t node, const Tpdo1& p) noexcept;
Frame packTpdo2(uint8_t node, const Tpdo2& p) noexcept;
std::optional<Rpdo1> parseRpdo1(const Frame& f) noexcept;
std::optional<Tpdo1> parseTpdo1(const Frame& f) noexcept;
std::optional<Tpdo2> parseTpdo2(const Frame& f) noexcept;

// --- SDO expedited download (write <= 4 bytes) ---
struct SdoWrite {
  uint16_t index = 0;
  uint8_t subindex = 0;
  uint32_t value = 0;
  uint8_t size = 1;  // 1, 2 or 4
};
Frame packSdoWrite(uint8_t node, const SdoWrite& w) noexcept;
std::optional<SdoWrite> parseSdoWrite(const Frame& f) noexcept;
Frame packSdoWriteAck(uint8_t node, uint16_t index, uint8_t sub) noexcept;
Frame packSdoAbort(uint8_t node, uint16_t index, uint8_t sub, uint32_t code) noexcept;
// The meaning of an SDO abort code (CiA 301 table 22), "unknown abort code" otherwise.
const char* sdoAbortText(uint32_t code) noexcept;
// For a response frame: true = acknowledged, false = aborted (abort code in *abort).
std::optional<bool> parseSdoResponse(const Frame& f, uint16_t index, uint8_t sub,
                                     uint32_t* abort) noexcept;
// --- SDO expedited upload (read <= 4 bytes) ---
Frame packSdoRead(uint8_t node, uint16_t index, uint8_t sub) noexcept;  // client request
// The server's expedited upload response carrying `value` (size 1, 2 or 4 bytes).
Frame packSdoReadResponse(uint8_t node, uint16_t index, uint8_t sub, uint32_t value,
                          uint8_t size) noexcept;
// For an upload response: true = value in *value, false = aborted (abort code in *abort).
std::optional<bool> parseSdoUpload(const Frame& f, uint16_t index, uint8_t sub, uint32_t* value,
                                   uint32_t* abort) noexcept;
// A read request for (index, sub) addressed to a server (the simulated drive's side).
bool isSdoRead(const Frame& f, uint16_t* index, uint8_t* sub) noexcept;
inline constexpr uint16_t kModesOfOperation = 0x6060;
inline constexpr uint16_t kErrorCode = 0x603F;  // CiA 402 "error code" (UNSIGNED16)
inline constexpr uint8_t kModeCsp = 8;

// --- EMCY ---
struct Emcy {
  uint16_t code = 0;  // 0x0000 = error reset / no error
  uint8_t error_register = 0;
  uint8_t vendor[5] = {};
};
Frame packEmcy(uint8_t node, const Emcy& e) noexcept;
std::optional<Emcy> parseEmcy(const Frame& f) noexcept;
const char* emcyText(uint16_t code) noexcept;  // "overcurrent", ... by the CiA 301/402 classes

// --- CiA 402 drive state machine ---
enum class DriveState : uint8_t {
  kNotReadyToSwitchOn = 0,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
const char* toString(DriveState s) noexcept;

// Controlword commands (bits 0..3, 7).
inline constexpr uint16_t kCwShutdown = 0x0006;
inline constexpr uint16_t kCwSwitchOn = 0x0007;
inline constexpr uint16_t kCwEnableOperation = 0x000F;
inline constexpr uint16_t kCwDisableVoltage = 0x0000;
inline constexpr uint16_t kCwQuickStop = 0x0002;
inline constexpr uint16_t kCwDisableOperation = 0x0007;
inline constexpr uint16_t kCwFaultReset = 0x0080;

// Statusword <-> state (CiA 402 table: masks 0x4F / 0x6F).
DriveState decodeStatusword(uint16_t sw) noexcept;
uint16_t encodeStatusword(DriveState s, bool warning, bool target_reached) noexcept;
inline constexpr uint16_t kSwWarning = 1U << 7;
inline constexpr uint16_t kSwTargetReached = 1U << 10;

// The drive side: applies controlwords as CiA 402 specifies. Fault reset acts on the rising
// edge of controlword bit 7 only, so a host that keeps bit 7 set cannot reset a fault twice.
class DriveStateMachine {
 public:
  DriveState state() const noexcept { return state_; }
  // Power-on initialisation finished: Not ready -> Switch on disabled.
  void powerUp() noexcept;
  void applyControlword(uint16_t cw) noexcept;  // RT-safe
  // A drive-detected error: Fault reaction active (completed by completeFaultReaction()).
  void raiseFault() noexcept;
  void completeFaultReaction() noexcept;
  bool enabled() const noexcept { return state_ == DriveState::kOperationEnabled; }

 private:
  DriveState state_ = DriveState::kNotReadyToSwitchOn;
  uint16_t last_cw_ = 0;
};

// The host side: the controlword that moves a drive in `s` one step toward operation enabled
// (want_enabled) or toward switch-on-disabled/ready (otherwise). In kFault it alternates bit 7
// (0x0000 then 0x0080) across calls so that the drive sees a rising edge; `prev` is the
// controlword sent last.
uint16_t nextControlword(DriveState s, bool want_enabled, uint16_t prev) noexcept;

}  // namespace drift::comms::can::cia402
