#pragma once
// Frame: one classic CAN or CAN FD frame in a transport-neutral form, plus the candump log text
// format ("(1700000000.123456) can0 123#DEADBEEF") used by the switchable frame log.
//
// `id` keeps the SocketCAN flag bits (CAN_EFF_FLAG, CAN_RTR_FLAG, CAN_ERR_FLAG) exactly as in
// struct can_frame::can_id, so that a Frame converts to and from the kernel structs bit for bit.

#include <linux/can.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace drift::comms::can {

struct Frame {
  uint32_t id = 0;    // can_id incl. CAN_EFF_FLAG / CAN_RTR_FLAG / CAN_ERR_FLAG
  uint8_t len = 0;    // payload bytes: 0..8 classic, 0..64 FD (one of the FD lengths)
  uint8_t flags = 0;  // CAN FD flags (CANFD_BRS, CANFD_ESI); 0 for classic frames
  bool fd = false;    // true: CAN FD frame (sent as struct canfd_frame)
  std::array<uint8_t, CANFD_MAX_DLEN> data{};

  bool isError() const noexcept { return (id & CAN_ERR_FLAG) != 0; }
  bool isExtended() const noexcept { return (id & CAN_EFF_FLAG) != 0; }
  bool isRemote() const noexcept { return (id & CAN_RTR_FLAG) != 0; }
  // The bare identifier without flag bits (11 or 29 bit).
  uint32_t rawId() const noexcept { return id & (isExtended() ? CAN_EFF_MASK : CAN_SFF_MASK); }
};

// A classic data frame with a standard 11-bit id (the motor protocols all use these).
Frame makeFrame(uint32_t sff_id, std::initializer_list<uint8_t> bytes) noexcept;

// True for payload lengths a CAN FD frame can carry (0..8, 12, 16, 20, 24, 32, 48, 64).
bool isValidFdLength(uint8_t len) noexcept;

bool operator==(const Frame& a, const Frame& b) noexcept;

// Formats `f` as one candump -L line without the newline: "(sec.usec) iface ID#DATA".
// Classic: ID is 3 hex digits (SFF) or 8 (EFF / error frames), RTR as "ID#R"; FD:
// "ID##<flags>DATA". Writes at most `cap` bytes incl. the terminating NUL and returns the length
// written (0 if it did not fit). RT-safe: no allocation, no locale, no stdio.
size_t formatCandump(char* out, size_t cap, int64_t stamp_ns, std::string_view iface,
                     const Frame& f) noexcept;
std::string formatCandump(int64_t stamp_ns, std::string_view iface, const Frame& f);

// One parsed candump -L line (used by tests and tools that check a frame log).
struct LoggedFrame {
  int64_t stamp_ns = 0;
  std::string iface;
  Frame frame;
};
std::optional<LoggedFrame> parseCandump(std::string_view line);

}  // namespace drift::comms::can
