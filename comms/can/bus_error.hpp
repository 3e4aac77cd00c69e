#pragma once
// Decoding of SocketCAN error frames (CAN_ERR_FLAG set; see <linux/can/error.h>) into the bus
// conditions a motor HAL reacts to: bus-off, controller error-passive / warning, restarted.

#include <cstdint>
#include <string>

#include "comms/can/frame.hpp"

namespace drift::comms::can {

enum class BusState : uint8_t { kErrorActive = 0, kWarning, kErrorPassive, kBusOff };
const char* toString(BusState s) noexcept;

struct BusErrorInfo {
  bool bus_off = false;         // CAN_ERR_BUSOFF: the controller left the bus
  bool restarted = false;       // CAN_ERR_RESTARTED: controller restarted (restart-ms)
  bool error_passive = false;   // CAN_ERR_CRTL_{RX,TX}_PASSIVE
  bool warning = false;         // CAN_ERR_CRTL_{RX,TX}_WARNING
  bool back_to_active = false;  // CAN_ERR_CRTL_ACTIVE
  bool overflow = false;        // CAN_ERR_CRTL_{RX,TX}_OVERFLOW
  bool tx_timeout = false;      // CAN_ERR_TX_TIMEOUT
  bool lost_arbitration = false;
  bool protocol = false;      // CAN_ERR_PROT
  bool transceiver = false;   // CAN_ERR_TRX
  bool no_ack = false;        // CAN_ERR_ACK
  bool bus_error = false;     // CAN_ERR_BUSERROR
  bool has_counters = false;  // CAN_ERR_CNT: data[6]/[7] valid
  uint8_t tx_errors = 0;
  uint8_t rx_errors = 0;
};

// RT-safe. Returns all-false for a frame without CAN_ERR_FLAG.
BusErrorInfo decodeErrorFrame(const Frame& f) noexcept;

// The bus state after an error frame, given the previous state (RT-safe).
BusState nextBusState(BusState prev, const BusErrorInfo& e) noexcept;

// Builders for the frames a controller reports (used by the mock bus and the tests).
Frame makeBusOffFrame() noexcept;
Frame makeRestartedFrame() noexcept;
Frame makeControllerFrame(uint8_t crtl_flags, uint8_t tx_errors, uint8_t rx_errors) noexcept;

// "bus-off", "error-passive (tx 130, rx 0)", ... for log lines (non-RT).
std::string describe(const BusErrorInfo& e);

// The error classes drift subscribes to with CAN_RAW_ERR_FILTER.
inline constexpr uint32_t kDefaultErrMask = 0x00000004U /*CRTL*/ | 0x00000040U /*BUSOFF*/ |
                                            0x00000100U /*RESTARTED*/ | 0x00000001U /*TX_TIMEOUT*/ |
                                            0x00000020U /*ACK*/ | 0x00000010U /*TRX*/;

}  // namespace drift::comms::can
