#pragma once
// Frame I/O on any file descriptor that carries struct can_frame / struct canfd_frame records:
// a SocketCAN raw socket, one end of a SOCK_SEQPACKET socketpair (the mock bus) or a connection
// to the mock bus broker. Message boundaries must be preserved by the descriptor (datagram or
// seqpacket semantics): one read() returns exactly one frame and its size (CAN_MTU or CANFD_MTU)
// says which kind it is, exactly as on a CAN_RAW socket with CAN_RAW_FD_FRAMES enabled.
//
// The descriptor is expected to be non-blocking (O_NONBLOCK); these functions never wait.

#include "comms/can/frame.hpp"

namespace drift::comms::can {

enum class IoStatus : uint8_t {
  kOk = 0,
  kWouldBlock,  // nothing to read / socket buffer full (EAGAIN)
  kNoBuffer,    // TX queue of the interface full (ENOBUFS): the frame is dropped, never retried
  kDown,        // interface down or bus-off (ENETDOWN), or the peer closed the connection
  kBadFrame,    // read a record of an unexpected size, or asked to send an invalid frame
  kError,       // any other errno (returned through `err`)
};

const char* toString(IoStatus s) noexcept;

// RT-safe: one non-blocking read(); `err` receives errno for kError/kDown.
IoStatus readFrame(int fd, Frame& out, int* err = nullptr) noexcept;
// RT-safe: one non-blocking write() of CAN_MTU (classic) or CANFD_MTU (FD) bytes.
IoStatus writeFrame(int fd, const Frame& f, int* err = nullptr) noexcept;

// Conversions to the kernel structs (exposed for tests and the vcan path).
void toKernel(const Frame& f, struct can_frame& out) noexcept;
void toKernel(const Frame& f, struct canfd_frame& out) noexcept;

}  // namespace drift::comms::can
