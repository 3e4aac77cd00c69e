#include "comms/can/bus_error.hpp"

#include <linux/can/error.h>

namespace drift::comms::can {

const char* toString(BusState s) noexcept {
  switch (s) {
    case BusState::kErrorActive:
      return "error-active";
    case BusState::kWarning:
      return "warning";
    case BusState::kErrorPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "?";
}

BusErrorInfo decodeErrorFrame(const Frame& f) noexcept {
  BusErrorInfo e;
  if (!f.isError()) return e;
  const uint32_t cls = f.id & CAN_ERR_MASK;
  e.bus_off = (cls & CAN_ERR_BUSOFF) != 0;
  e.restarted = (cls & CAN_ERR_RESTARTED) != 0;
  e.tx_timeout = (cls & CAN_ERR_TX_TIMEOUT) != 0;
  e.lost_arbitration = (cls & CAN_ERR_LOSTARB) != 0;
  e.protocol = (cls & CAN_ERR_PROT) != 0;
  e.transceiver = (cls & CAN_ERR_TRX) != 0;
  e.no_ack = (cls & CAN_ERR_ACK) != 0;
  e.bus_error = (cls & CAN_ERR_BUSERROR) != 0;
  if ((cls & CAN_ERR_CRTL) != 0 && f.len >= 2) {
    const uint8_t c = f.data[1];
    e.error_passive = (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    e.warning = (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    e.back_to_active = (c & CAN_ERR_CRTL_ACTIVE) != 0;
    e.overflow = (c & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) != 0;
  }
  if ((cls & CAN_ERR_CNT) != 0 && f.len >= 8) {
    e.has_counters = true;
    e.tx_errors = f.data[6];
    e.rx_errors = f.data[7];
  }
  return e;
}

BusState nextBusState(BusState prev, const BusErrorInfo& e) noexcept {
  if (e.bus_off) return BusState::kBusOff;
  if (e.restarted || e.back_to_active) return BusState::kErrorActive;
  if (e.error_passive) return BusState::kErrorPassive;
  if (e.warning) return prev == BusState::kErrorPassive ? prev : BusState::kWarning;
  return prev;
}

Frame makeBusOffFrame() noexcept {
  Frame f;
  f.id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  f.len = CAN_ERR_DLC;
  return f;
}

Frame makeRestartedFrame() noexcept {
  Frame f;
  f.id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  f.len = CAN_ERR_DLC;
  return f;
}

Frame makeControllerFrame(uint8_t crtl_flags, uint8_t tx_errors, uint8_t rx_errors) noexcept {
  Frame f;
  f.id = CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_CNT;
  f.len = CAN_ERR_DLC;
  f.data[1] = crtl_flags;
  f.data[6] = tx_errors;
  f.data[7] = rx_errors;
  return f;
}

std::string describe(const BusErrorInfo& e) {
  std::string s;
  auto add = [&s](const char* w) { s += (s.empty() ? "" : ", ") + std::string(w); };
  if (e.bus_off) add("bus-off");
  if (e.restarted) add("controller restarted");
  if (e.error_passive) add("error-passive");
  if (e.warning) add("error-warning");
  if (e.back_to_active) add("back to error-active");
  if (e.overflow) add("controller buffer overflow");
  if (e.tx_timeout) add("tx timeout");
  if (e.lost_arbitration) add("lost arbitration");
  if (e.protocol) add("protocol violation");
  if (e.transceiver) add("transceiver problem");
  if (e.no_ack) add("no ack");
  if (e.bus_error) add("bus error");
  if (s.empty()) s = "unspecified error frame";
  if (e.has_counters) {
    s += " (tx errors " + std::to_string(e.tx_errors) + ", rx errors " +
         std::to_string(e.rx_errors) + ")";
  }
  return s;
}

}  // namespace drift::comms::can
