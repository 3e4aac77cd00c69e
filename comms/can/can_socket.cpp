#include "comms/can/can_socket.hpp"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>

namespace drift::comms::can {

namespace {
void bump(std::atomic<uint64_t>& c) noexcept {
  // relaxed: single writer, independent counter (see SocketCounters); load+store instead of a
  // locked RMW because only the owning thread ever writes it.
  c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

Result<void> setNonBlocking(int fd, const std::string& name) {
  const int fl = ::fcntl(fd, F_GETFL, 0);
  if (fl < 0 || ::fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
    return errnoError(name + ": cannot set O_NONBLOCK");
  }
  return {};
}

bool idMatches(const CanFilter& flt, uint32_t id) noexcept {
  const bool inv = (flt.id & CAN_INV_FILTER) != 0;
  const uint32_t fid = flt.id & ~CAN_INV_FILTER;
  const bool m = (id & flt.mask) == (fid & flt.mask);
  return inv ? !m : m;
}
}  // namespace

bool filterAccepts(const std::vector<CanFilter>& filters, uint32_t err_mask,
                   const Frame& f) noexcept {
  if (f.isError()) return (f.id & CAN_ERR_MASK & err_mask) != 0;
  if (filters.empty()) return true;
  for (const auto& flt : filters) {
    if (idMatches(flt, f.id)) return true;
  }
  return false;
}

CanSocket::CanSocket(std::string name, int fd, bool mock, CanSocketOptions opts)
    : name_(std::move(name)), fd_(fd), mock_(mock), opts_(std::move(opts)) {}

CanSocket::~CanSocket() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::unique_ptr<CanSocket>> CanSocket::adopt(const std::string& name, int fd,
                                                    const CanSocketOptions& opts) {
  if (fd < 0) return makeError(name + ": invalid descriptor");
  auto nb = setNonBlocking(fd, name);
  if (!nb) {
    ::close(fd);
    return makeError(nb.error());
  }
  return std::unique_ptr<CanSocket>(new CanSocket(name, fd, true, opts));
}

Result<std::unique_ptr<CanSocket>> CanSocket::open(const std::string& iface,
                                                   const CanSocketOptions& opts) {
  constexpr std::string_view kMock = "mock:";
  if (iface.rfind(kMock, 0) == 0) {
    const std::string path = iface.substr(kMock.size());
    sockaddr_un addr{};
    if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
      return makeError(iface + ": mock bus path must be 1.." +
                       std::to_string(sizeof(addr.sun_path) - 1) + " characters");
    }
    const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (fd < 0) return errnoError(iface + ": socket(AF_UNIX, SOCK_SEQPACKET)");
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size());
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
      auto e = errnoError(iface + ": cannot connect to the mock bus broker at '" + path +
                          "' (is drift-canmotors or a MockBus running?)");
      ::close(fd);
      return e;
    }
    if (opts.rcvbuf_bytes > 0) {
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &opts.rcvbuf_bytes, sizeof(opts.rcvbuf_bytes));
    }
    auto nb = setNonBlocking(fd, iface);
    if (!nb) {
      ::close(fd);
      return makeError(nb.error());
    }
    return std::unique_ptr<CanSocket>(new CanSocket(iface, fd, true, opts));
  }

  if (iface.empty() || iface.size() >= IFNAMSIZ) {
    return makeError("'" + iface + "': CAN interface name must be 1.." +
                     std::to_string(IFNAMSIZ - 1) + " characters");
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW);
  if (fd < 0) {
    return errnoError(iface +
                      ": socket(PF_CAN, SOCK_RAW, CAN_RAW) failed (no CAN support in "
                      "this kernel? modprobe can_raw)");
  }
  auto fail = [&](const std::string& what) {
    auto e = errnoError(iface + ": " + what);
    ::close(fd);
    return e;
  };
  const unsigned idx = ::if_nametoindex(iface.c_str());
  if (idx == 0) return fail("no such network interface (ip link add / ip link set up?)");
  if (opts.fd_frames) {
    const int on = 1;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) < 0) {
      return fail("CAN_RAW_FD_FRAMES not supported");
    }
  }
  if (!opts.filters.empty()) {
    std::vector<can_filter> k(opts.filters.size());
    for (size_t i = 0; i < k.size(); ++i) {
      k[i].can_id = opts.filters[i].id;
      k[i].can_mask = opts.filters[i].mask;
    }
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                     static_cast<socklen_t>(k.size() * sizeof(can_filter))) < 0) {
      return fail("setsockopt(CAN_RAW_FILTER)");
    }
  }
  const can_err_mask_t em = opts.err_mask;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &em, sizeof(em)) < 0) {
    return fail("setsockopt(CAN_RAW_ERR_FILTER)");
  }
  const int own = opts.recv_own ? 1 : 0;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof(own)) < 0) {
    return fail("setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  if (opts.rcvbuf_bytes > 0) {
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &opts.rcvbuf_bytes, sizeof(opts.rcvbuf_bytes));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(idx);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) return fail("bind()");
  return std::unique_ptr<CanSocket>(new CanSocket(iface, fd, false, opts));
}

IoStatus CanSocket::send(const Frame& f) noexcept {
  if (f.fd && !opts_.fd_frames) return IoStatus::kBadFrame;
  int err = 0;
  const IoStatus s = writeFrame(fd_, f, &err);
  switch (s) {
    case IoStatus::kOk:
      bump(counters_.tx);
      break;
    case IoStatus::kNoBuffer:
    case IoStatus::kWouldBlock:
      bump(counters_.tx_dropped);
      break;
    default:
      last_errno_ = err;
      bump(counters_.tx_errors);
      break;
  }
  return s;
}

IoStatus CanSocket::receive(Frame& f) noexcept {
  // Bounded: a mock endpoint may have to skip filtered frames; give up after a few so that one
  // call stays short (the caller drains in a bounded loop anyway).
  for (int i = 0; i < 64; ++i) {
    int err = 0;
    const IoStatus s = readFrame(fd_, f, &err);
    if (s == IoStatus::kWouldBlock) return s;
    if (s != IoStatus::kOk) {
      last_errno_ = err;
      bump(counters_.rx_errors);
      return s;
    }
    if (f.fd && !opts_.fd_frames) {
      bump(counters_.rx_filtered);
      continue;
    }
    if (mock_ && !filterAccepts(opts_.filters, opts_.err_mask, f)) {
      bump(counters_.rx_filtered);
      continue;
    }
    bump(f.isError() ? counters_.error_frames : counters_.rx);
    return s;
  }
  return IoStatus::kWouldBlock;
}

bool socketCanAvailable() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

}  // namespace drift::comms::can
