#include "comms/can/mock_bus.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>

#include "comms/can/bus_error.hpp"

namespace drift::comms::can {

namespace {
constexpr size_t kMaxPerEndpointPerRound = 512;  // keeps one round bounded under a flood

void setBuffers(int fd) {
  // Room for a few hundred frames per direction; the kernel caps it at wmem_max/rmem_max.
  const int sz = 1 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sz, sizeof(sz));
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &sz, sizeof(sz));
}
}  // namespace

MockBus::MockBus(std::string name, const Clock& clock) : name_(std::move(name)), clock_(clock) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

MockBus::~MockBus() {
  stop();
  for (int fd : fds_)
    ::close(fd);
  for (auto& r : requests_) {
    if (r.kind == Request::kAddFd) ::close(r.fd);
  }
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(listen_path_.c_str());
  }
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

Result<void> MockBus::listen(const std::string& path) {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return makeError("mock bus '" + name_ + "': socket path '" + path + "' is empty or too long");
  }
  if (listen_fd_ >= 0) return makeError("mock bus '" + name_ + "': already listening");
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return errnoError("mock bus '" + name_ + "': socket(AF_UNIX, SOCK_SEQPACKET)");
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  ::unlink(path.c_str());
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0 || ::listen(fd, 16) < 0) {
    auto e = errnoError("mock bus '" + name_ + "': cannot listen on '" + path + "'");
    ::close(fd);
    return e;
  }
  listen_fd_ = fd;
  listen_path_ = path;
  return {};
}

Result<std::unique_ptr<CanSocket>> MockBus::attach(const std::string& endpoint_name,
                                                   const CanSocketOptions& opts) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) < 0) {
    return errnoError("mock bus '" + name_ + "': socketpair()");
  }
  setBuffers(sv[0]);
  setBuffers(sv[1]);
  ::fcntl(sv[0], F_SETFL, ::fcntl(sv[0], F_GETFL, 0) | O_NONBLOCK);
  post(Request{Request::kAddFd, sv[0], {}});
  return CanSocket::adopt(endpoint_name, sv[1], opts);
}

void MockBus::post(Request r) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    requests_.push_back(r);
  }
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
}

void MockBus::inject(const Frame& error_frame) {
  post(Request{Request::kInject, -1, error_frame});
}

void MockBus::setBusOff(bool off) {
  post(Request{off ? Request::kBusOff : Request::kBusOn, -1, {}});
}

void MockBus::setLog(FrameLog* log) {
  std::lock_guard<std::mutex> lk(mu_);
  pending_log_ = log;
  log_changed_ = true;
}

void MockBus::applyRequests() {
  std::vector<Request> reqs;
  {
    std::lock_guard<std::mutex> lk(mu_);
    reqs.swap(requests_);
    if (log_changed_) {
      log_ = pending_log_;
      if (log_ != nullptr) log_iface_ = log_->addInterface(name_);
      log_changed_ = false;
    }
  }
  for (auto& r : reqs) {
    switch (r.kind) {
      case Request::kAddFd:
        fds_.push_back(r.fd);
        break;
      case Request::kInject:
        broadcast(r.frame, -1);
        break;
      case Request::kBusOff:
        // The controller reports bus-off, then nothing gets through until it restarts.
        broadcast(makeBusOffFrame(), -1);
        bus_off_ = true;
        break;
      case Request::kBusOn:
        if (bus_off_) {
          bus_off_ = false;
          broadcast(makeRestartedFrame(), -1);
        }
        break;
    }
  }
  // relaxed: statistics (see header).
  endpoint_count_.store(fds_.size(), std::memory_order_relaxed);
}

void MockBus::acceptPending() {
  if (listen_fd_ < 0) return;
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    setBuffers(fd);
    fds_.push_back(fd);
  }
}

void MockBus::broadcast(const Frame& f, int from_fd) {
  if (log_ != nullptr) log_->logFromRT(clock_.nowNs(), log_iface_, f);
  for (int fd : fds_) {
    if (fd == from_fd) continue;
    const IoStatus s = writeFrame(fd, f);
    if (s != IoStatus::kOk) dropped_full_.fetch_add(1, std::memory_order_relaxed);
  }
}

size_t MockBus::pump(int timeout_ms) {
  applyRequests();
  acceptPending();
  std::vector<pollfd> pfds;
  pfds.reserve(fds_.size() + 2);
  for (int fd : fds_)
    pfds.push_back({fd, POLLIN, 0});
  pfds.push_back({wake_fd_, POLLIN, 0});
  if (listen_fd_ >= 0) pfds.push_back({listen_fd_, POLLIN, 0});
  const int r = ::poll(pfds.data(), pfds.size(), timeout_ms);
  if (r <= 0) return 0;
  uint64_t drain = 0;
  [[maybe_unused]] const ssize_t n = ::read(wake_fd_, &drain, sizeof(drain));
  applyRequests();
  acceptPending();
  size_t forwarded = 0;
  std::vector<int> closed;
  // Round-robin one frame per endpoint at a time, so that the interleaving on the bus follows
  // the senders roughly in time order rather than endpoint order.
  std::vector<int> active(fds_.begin(), fds_.end());
  for (size_t round = 0; round < kMaxPerEndpointPerRound && !active.empty(); ++round) {
    for (size_t i = 0; i < active.size();) {
      Frame f;
      const IoStatus s = readFrame(active[i], f);
      if (s == IoStatus::kOk) {
        if (bus_off_) {
          dropped_bus_off_.fetch_add(1, std::memory_order_relaxed);
        } else {
          broadcast(f, active[i]);
          ++forwarded;
        }
        ++i;
        continue;
      }
      if (s == IoStatus::kDown) closed.push_back(active[i]);
      active.erase(active.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
  for (int fd : closed) {
    fds_.erase(std::remove(fds_.begin(), fds_.end(), fd), fds_.end());
    ::close(fd);
  }
  forwarded_.fetch_add(forwarded, std::memory_order_relaxed);
  endpoint_count_.store(fds_.size(), std::memory_order_relaxed);
  return forwarded;
}

void MockBus::appendPollFds(std::vector<pollfd>& out) const {
  for (int fd : fds_)
    out.push_back({fd, POLLIN, 0});
  out.push_back({wake_fd_, POLLIN, 0});
  if (listen_fd_ >= 0) out.push_back({listen_fd_, POLLIN, 0});
}

void MockBus::start() {
  if (running_.exchange(true, std::memory_order_relaxed)) return;
  thread_ = std::thread([this] {
    while (running_.load(std::memory_order_relaxed))
      pump(5);
  });
}

void MockBus::stop() {
  if (!running_.exchange(false, std::memory_order_relaxed)) return;
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
  thread_.join();
}

}  // namespace drift::comms::can
