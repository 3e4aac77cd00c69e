#pragma once
// CanSocket: one CAN bus endpoint, non-blocking, with receive filters and error frames.
//
// Interface names:
//   "can0", "vcan1", ...   a SocketCAN raw socket (PF_CAN, SOCK_RAW, CAN_RAW) bound to it;
//   "mock:/run/x.sock"     a connection to a mock bus broker listening on that UNIX path
//                          (see mock_bus.hpp); frames are the same struct can_frame records.
// Both kinds go through the same frame I/O (frame_io.hpp). On a mock endpoint the receive
// filters and the error mask are applied in user space with the kernel's semantics, so code
// above this class cannot tell the two apart.
//
// Thread contract: open() and the destructor from a non-RT thread; send()/receive() from one
// thread at a time (the RT thread of the HAL); counters() from any thread.

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "comms/can/bus_error.hpp"
#include "comms/can/frame_io.hpp"

namespace drift::comms::can {

struct CanFilter {
  uint32_t id = 0;    // may carry CAN_INV_FILTER / CAN_EFF_FLAG like struct can_filter
  uint32_t mask = 0;  // 0 = accept every id
};

struct CanSocketOptions {
  bool fd_frames = false;               // CAN_RAW_FD_FRAMES: also send/receive CAN FD frames
  std::vector<CanFilter> filters;       // empty: accept all data frames
  uint32_t err_mask = kDefaultErrMask;  // CAN_RAW_ERR_FILTER classes; 0 = no error frames
  bool recv_own = false;                // CAN_RAW_RECV_OWN_MSGS (real sockets only)
  int rcvbuf_bytes = 0;                 // SO_RCVBUF; 0 = system default
};

// Counters of one endpoint. Written only by the thread that calls send()/receive(); read by
// telemetry. Each is an independent monotonic count, so every access is memory_order_relaxed:
// no other data is published through them.
struct SocketCounters {
  std::atomic<uint64_t> tx{0};            // frames written
  std::atomic<uint64_t> tx_dropped{0};    // ENOBUFS / EAGAIN: TX queue full, frame dropped
  std::atomic<uint64_t> tx_errors{0};     // other write errors (ENETDOWN while bus-off, ...)
  std::atomic<uint64_t> rx{0};            // data frames accepted
  std::atomic<uint64_t> rx_filtered{0};   // mock endpoint: frames the filters rejected
  std::atomic<uint64_t> rx_errors{0};     // read errors and malformed records
  std::atomic<uint64_t> error_frames{0};  // error frames received
};

bool filterAccepts(const std::vector<CanFilter>& filters, uint32_t err_mask,
                   const Frame& f) noexcept;

class CanSocket {
 public:
  static Result<std::unique_ptr<CanSocket>> open(const std::string& iface,
                                                 const CanSocketOptions& opts);
  // Wraps a descriptor that already carries frames (one end of a socketpair); takes ownership.
  static Result<std::unique_ptr<CanSocket>> adopt(const std::string& name, int fd,
                                                  const CanSocketOptions& opts);
  ~CanSocket();
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;

  // RT-safe. kNoBuffer/kWouldBlock are counted as tx_dropped and never retried.
  IoStatus send(const Frame& f) noexcept;
  // RT-safe. Returns the next accepted frame (data or error frame) or kWouldBlock.
  IoStatus receive(Frame& f) noexcept;

  int fd() const { return fd_; }
  const std::string& name() const { return name_; }
  bool isMock() const { return mock_; }
  const SocketCounters& counters() const { return counters_; }
  int lastErrno() const { return last_errno_; }

 private:
  CanSocket(std::string name, int fd, bool mock, CanSocketOptions opts);
  std::string name_;
  int fd_ = -1;
  bool mock_ = false;
  CanSocketOptions opts_;
  SocketCounters counters_;
  int last_errno_ = 0;  // RT thread only
};

// True if this kernel can open a PF_CAN socket (CAN support present); for test skips.
bool socketCanAvailable();

}  // namespace drift::comms::can
