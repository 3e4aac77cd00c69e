// driftd under a fake systemd: the test owns the NOTIFY_SOCKET (an AF_UNIX datagram socket)
// and checks READY=1, periodic WATCHDOG=1, that the pings stop when the executor hangs, and
// STOPPING=1 on SIGTERM.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

// The fake systemd side. A reader thread drains the socket continuously, as systemd does: an
// AF_UNIX datagram queue is short (net.unix.max_dgram_qlen), and a sender whose queue is full
// blocks in sd_notify().
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    path.copy(a.sun_path, sizeof(a.sun_path) - 1);
    ::unlink(path.c_str());
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    if (ok_) reader_ = std::thread([this] { readLoop(); });
  }
  ~NotifySocket() {
    stop_.store(true);
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  bool ok() const { return ok_; }

  std::vector<std::string> messages() const {
    std::lock_guard<std::mutex> g(mu_);
    return msgs_;
  }
  size_t size() const { return messages().size(); }
  // Index of the first message at or after `from` containing `needle`, waiting up to
  // timeout_s for it; npos if none arrived.
  size_t find(const std::string& needle, size_t from, double timeout_s) const {
    size_t found = std::string::npos;
    waitFor(
        [&] {
          const auto m = messages();
          for (size_t i = from; i < m.size(); ++i) {
            if (m[i].find(needle) != std::string::npos) {
              found = i;
              return true;
            }
          }
          return false;
        },
        timeout_s);
    return found;
  }

 private:
  void readLoop() {
    while (!stop_.load()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) continue;
      std::lock_guard<std::mutex> g(mu_);
      msgs_.emplace_back(buf, static_cast<size_t>(n));
    }
  }

  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
  std::thread reader_;
  std::atomic<bool> stop_{false};  // seq_cst: test code, set once at destruction
  mutable std::mutex mu_;
  std::vector<std::string> msgs_;
};

int count(const std::vector<std::string>& msgs, const std::string& needle, size_t from = 0,
          size_t to = std::string::npos) {
  int n = 0;
  for (size_t i = from; i < msgs.size() && i < to; ++i)
    if (msgs[i].find(needle) != std::string::npos) ++n;
  return n;
}

TEST(DriftdNotify, ReadyWatchdogAndPingsStopWhenTheExecutorHangs) {
  TempDir sockdir("notify");
  NotifySocket sock(sockdir.file("notify.sock"));
  ASSERT_TRUE(sock.ok()) << "cannot bind " << sockdir.file("notify.sock");
  // 1 s watchdog: driftd checks progress (and pings) every 250 ms. The executor is frozen
  // after 4 s of supervision.
  Daemon d("notify", {}, {"--test-hang-executor-after", "4"},
           {{"NOTIFY_SOCKET", sockdir.file("notify.sock")}, {"WATCHDOG_USEC", "1000000"}});

  const size_t ready = sock.find("READY=1", 0, 60.0);
  ASSERT_NE(ready, std::string::npos) << "no READY=1 within 60 s; driftd log:\n" << d.log();
  const auto msgs = sock.messages();
  EXPECT_NE(msgs[ready].find("STATUS=active"), std::string::npos) << msgs[ready];
  EXPECT_EQ(count(msgs, "WATCHDOG=1", 0, ready), 0) << "a watchdog ping came before READY=1";
  // READY=1 means the executor ticks on real HAL state.
  EXPECT_TRUE(d.waitMoving(60.0));

  // Periodic pings while the executor runs.
  size_t at = ready;
  for (int i = 0; i < 3; ++i) {
    at = sock.find("WATCHDOG=1", at + 1, 30.0);
    ASSERT_NE(at, std::string::npos) << "watchdog ping " << i << " missing; driftd log:\n"
                                     << d.log();
  }

  // The hang: the supervisor must notice that the tick counter stopped and stop pinging.
  ASSERT_TRUE(d.waitLog("TEST ONLY (--test-hang-executor-after)", 60.0)) << d.log();
  const size_t stalled = sock.find("STATUS=STALLED", at + 1, 60.0);
  ASSERT_NE(stalled, std::string::npos) << "no STALLED status after the hang; driftd log:\n"
                                        << d.log();
  ::usleep(3'000'000);  // 12 ping periods
  EXPECT_EQ(count(sock.messages(), "WATCHDOG=1", stalled), 0)
      << "watchdog pings continued although the executor is hung";
  EXPECT_NE(d.log().find("executor stalled"), std::string::npos) << d.log();

  // SIGTERM: STOPPING=1 is announced; a hung executor cannot reach the safe state, and driftd
  // says so with a non-zero exit instead of pretending.
  const size_t before_stop = sock.size();
  const auto code = d.stop(SIGTERM, 60.0);
  ASSERT_TRUE(code.has_value()) << "driftd did not exit after SIGTERM";
  EXPECT_EQ(*code, 1);
  EXPECT_NE(sock.find("STOPPING=1", before_stop, 10.0), std::string::npos);
  EXPECT_EQ(count(sock.messages(), "WATCHDOG=1", stalled), 0);
  EXPECT_NE(d.log().find("the safe state was not reached"), std::string::npos) << d.log();
}

TEST(DriftdNotify, StoppingOnCleanShutdown) {
  TempDir sockdir("notify2");
  NotifySocket sock(sockdir.file("notify.sock"));
  ASSERT_TRUE(sock.ok());
  Daemon d("notify2", {}, {}, {{"NOTIFY_SOCKET", sockdir.file("notify.sock")}});
  ASSERT_NE(sock.find("READY=1", 0, 60.0), std::string::npos) << d.log();
  ASSERT_TRUE(d.waitMoving(60.0)) << d.log();
  const auto code = d.stop(SIGTERM, 60.0);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << d.log();
  EXPECT_NE(sock.find("STOPPING=1", 0, 10.0), std::string::npos) << d.log();
  // Without WATCHDOG_USEC there is no watchdog to ping.
  EXPECT_EQ(count(sock.messages(), "WATCHDOG=1"), 0);
}

}  // namespace
}  // namespace drift::ops_test
