#pragma once
// MockBus: a virtual CAN bus for tests and simulation, on a kernel without CAN support.
//
// Every endpoint is a SOCK_SEQPACKET socket that carries struct can_frame / canfd_frame records
// (so the endpoints run the very same frame I/O as a CAN_RAW socket). The bus keeps the other
// end of each endpoint and broadcasts every frame it reads from one endpoint to every other
// endpoint, like a real bus with the default SocketCAN loopback (a sender does not hear its own
// frame). Endpoints come from two places:
//   attach()          a socketpair inside this process (tests, simulated motors);
//   listen(path)      a UNIX-domain SOCK_SEQPACKET listening socket: another process opens
//                     interface "mock:<path>" (CanSocket::open) and becomes an endpoint, so
//                     driftd can run as a real process against simulated motors.
// The bus also plays the CAN controller for fault injection: inject() delivers an error frame
// to every endpoint, and setBusOff(true) reports bus-off and discards all traffic until
// setBusOff(false) reports "controller restarted" (what restart-ms does on a real interface).
// With a FrameLog attached, every frame on the bus (and every injected error frame) is logged
// in candump format, stamped with the bus's clock.
//
// Thread contract: pump() from one thread at a time (either the owner, for deterministic
// tick-by-tick tests, or the thread start() runs). attach(), inject(), setBusOff() and the
// counters may be called from any thread: they go through a mutex-guarded request list that
// pump() applies.

#include <poll.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "comms/can/can_socket.hpp"
#include "comms/can/clock.hpp"
#include "comms/can/frame_log.hpp"

namespace drift::comms::can {

class MockBus {
 public:
  explicit MockBus(std::string name, const Clock& clock = monotonicClock());
  ~MockBus();
  MockBus(const MockBus&) = delete;
  MockBus& operator=(const MockBus&) = delete;

  const std::string& name() const { return name_; }

  // Listens on a UNIX path (a stale socket file is replaced). Interface name: "mock:" + path.
  Result<void> listen(const std::string& path);
  // A new in-process endpoint (non-blocking). Delivery starts with the next pump().
  Result<std::unique_ptr<CanSocket>> attach(const std::string& endpoint_name,
                                            const CanSocketOptions& opts = {});

  // One round: accept pending connections, forward every frame that is queued now.
  // Waits up to timeout_ms for traffic when nothing is queued. Returns frames forwarded.
  size_t pump(int timeout_ms);
  // For a caller that multiplexes several buses in one thread: the descriptors pump() waits on
  // (same thread as pump()). Poll them, then call pump(0).
  void appendPollFds(std::vector<struct pollfd>& out) const;
  // Runs pump() in a background thread until stop() (or the destructor).
  void start();
  void stop();

  void inject(const Frame& error_frame);  // delivered to every endpoint
  void setBusOff(bool off);               // bus-off: report it, then drop all traffic
  void setLog(FrameLog* log);             // nullptr switches logging off

  // relaxed loads: statistics only (see the members).
  uint64_t forwarded() const { return forwarded_.load(std::memory_order_relaxed); }
  uint64_t droppedFull() const { return dropped_full_.load(std::memory_order_relaxed); }
  uint64_t droppedBusOff() const { return dropped_bus_off_.load(std::memory_order_relaxed); }
  size_t endpoints() const { return endpoint_count_.load(std::memory_order_relaxed); }

 private:
  struct Request {
    enum Kind { kAddFd, kInject, kBusOff, kBusOn } kind;
    int fd = -1;
    Frame frame;
  };
  void post(Request r);
  void applyRequests();
  void broadcast(const Frame& f, int from_fd);
  void acceptPending();

  std::string name_;
  const Clock& clock_;
  std::string listen_path_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;         // eventfd: wakes a pump() blocked in poll() when a request is posted
  std::vector<int> fds_;     // broker-side ends; pump thread only
  bool bus_off_ = false;     // pump thread only
  FrameLog* log_ = nullptr;  // pump thread only (set through setLog under mu_)
  FrameLog* pending_log_ = nullptr;
  bool log_changed_ = false;
  uint16_t log_iface_ = 0;
  std::mutex mu_;  // guards requests_, pending_log_, log_changed_
  std::vector<Request> requests_;
  // relaxed: statistics written by the pump thread, read anywhere; they publish nothing else.
  std::atomic<uint64_t> forwarded_{0};
  std::atomic<uint64_t> dropped_full_{0};
  std::atomic<uint64_t> dropped_bus_off_{0};
  std::atomic<size_t> endpoint_count_{0};
  // relaxed: a stop flag polled by the pump thread; join() orders everything else.
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace drift::comms::can
