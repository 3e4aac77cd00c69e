// Frame I/O on socketpairs, the mock bus (broadcast, filters, error frames, bus-off, UNIX-path
// endpoints across processes), TX-queue-full handling and the frame log.
#include "comms/can/mock_bus.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include "comms/can/bus_error.hpp"
#include "comms/can/frame_io.hpp"

namespace drift::comms::can {
namespace {

std::string tmpPath(const std::string& tag) {
  return "/tmp/drift-can-test-" + std::to_string(::getpid()) + "-" + tag;
}

// Pumps until `sock` has a frame or `rounds` pumps passed (no wall-clock assertions).
IoStatus receiveAfterPump(MockBus& bus, CanSocket& sock, Frame& f, int rounds = 50) {
  for (int i = 0; i < rounds; ++i) {
    const IoStatus s = sock.receive(f);
    if (s != IoStatus::kWouldBlock) return s;
    bus.pump(10);
  }
  return sock.receive(f);
}

TEST(FrameIo, ClassicAndFdRecordsOnASocketpair) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  const Frame c = makeFrame(0x123, {1, 2, 3});
  Frame fd;
  fd.id = 0x321;
  fd.fd = true;
  fd.flags = CANFD_BRS;
  fd.len = 64;
  fd.data[63] = 0xAB;
  ASSERT_EQ(writeFrame(sv[0], c), IoStatus::kOk);
  ASSERT_EQ(writeFrame(sv[0], fd), IoStatus::kOk);
  Frame r;
  ASSERT_EQ(readFrame(sv[1], r), IoStatus::kOk);
  EXPECT_TRUE(r == c);
  EXPECT_FALSE(r.fd);
  ASSERT_EQ(readFrame(sv[1], r), IoStatus::kOk);
  EXPECT_TRUE(r == fd);
  EXPECT_TRUE(r.fd);
  EXPECT_EQ(readFrame(sv[1], r), IoStatus::kWouldBlock);
  // A record of the wrong size is rejected, not misread.
  const char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(::write(sv[0], junk, sizeof(junk)), 5);
  EXPECT_EQ(readFrame(sv[1], r), IoStatus::kBadFrame);
  Frame bad = makeFrame(1, {});
  bad.len = 9;  // classic frames carry at most 8 bytes
  EXPECT_EQ(writeFrame(sv[0], bad), IoStatus::kBadFrame);
  bad.fd = true;
  bad.len = 13;  // not a CAN FD length
  EXPECT_EQ(writeFrame(sv[0], bad), IoStatus::kBadFrame);
  ::close(sv[0]);
  EXPECT_EQ(readFrame(sv[1], r), IoStatus::kDown);
  ::close(sv[1]);
}

TEST(MockBus, BroadcastsToEveryOtherEndpoint) {
  MockBus bus("bus0");
  auto a = bus.attach("a");
  auto b = bus.attach("b");
  auto c = bus.attach("c");
  ASSERT_TRUE(a && b && c);
  bus.pump(0);
  EXPECT_EQ(bus.endpoints(), 3U);
  const Frame f = makeFrame(0x10, {0xAA});
  ASSERT_EQ(a.value()->send(f), IoStatus::kOk);
  Frame r;
  ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
  EXPECT_TRUE(r == f);
  ASSERT_EQ(c.value()->receive(r), IoStatus::kOk);
  EXPECT_TRUE(r == f);
  bus.pump(0);
  EXPECT_EQ(a.value()->receive(r), IoStatus::kWouldBlock);  // no echo to the sender
  EXPECT_EQ(bus.forwarded(), 1U);
  EXPECT_EQ(a.value()->counters().tx.load(), 1U);
  EXPECT_EQ(b.value()->counters().rx.load(), 1U);
}

TEST(MockBus, FiltersAndErrorMaskBehaveLikeCanRaw) {
  MockBus bus("bus0");
  CanSocketOptions only100;
  only100.filters = {{0x100, CAN_SFF_MASK}};
  only100.err_mask = 0;  // no error frames
  CanSocketOptions inverse;
  inverse.filters = {{0x100 | CAN_INV_FILTER, CAN_SFF_MASK}};
  auto tx = bus.attach("tx");
  auto f1 = bus.attach("only100", only100);
  auto f2 = bus.attach("not100", inverse);
  ASSERT_TRUE(tx && f1 && f2);
  bus.pump(0);
  ASSERT_EQ(tx.value()->send(makeFrame(0x100, {1})), IoStatus::kOk);
  ASSERT_EQ(tx.value()->send(makeFrame(0x101, {2})), IoStatus::kOk);
  for (int i = 0; i < 3; ++i)
    bus.pump(5);
  bus.inject(makeBusOffFrame());  // after the data frames, so the arrival order is fixed
  for (int i = 0; i < 3; ++i)
    bus.pump(5);
  Frame r;
  ASSERT_EQ(f1.value()->receive(r), IoStatus::kOk);
  EXPECT_EQ(r.rawId(), 0x100U);
  EXPECT_EQ(f1.value()->receive(r), IoStatus::kWouldBlock);
  EXPECT_EQ(f1.value()->counters().rx_filtered.load(), 2U);  // 0x101 and the error frame
  ASSERT_EQ(f2.value()->receive(r), IoStatus::kOk);
  EXPECT_EQ(r.rawId(), 0x101U);
  ASSERT_EQ(f2.value()->receive(r), IoStatus::kOk);  // default err mask includes bus-off
  EXPECT_TRUE(r.isError());
  EXPECT_TRUE(decodeErrorFrame(r).bus_off);
  EXPECT_EQ(f2.value()->counters().error_frames.load(), 1U);
}

TEST(MockBus, BusOffDropsTrafficUntilRestart) {
  MockBus bus("bus0");
  auto a = bus.attach("a");
  auto b = bus.attach("b");
  ASSERT_TRUE(a && b);
  bus.setBusOff(true);
  bus.pump(0);
  Frame r;
  ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
  EXPECT_TRUE(decodeErrorFrame(r).bus_off);
  ASSERT_EQ(a.value()->send(makeFrame(0x1, {1})), IoStatus::kOk);
  for (int i = 0; i < 5; ++i)
    bus.pump(5);
  EXPECT_EQ(b.value()->receive(r), IoStatus::kWouldBlock);
  EXPECT_EQ(bus.droppedBusOff(), 1U);
  bus.setBusOff(false);
  ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
  EXPECT_TRUE(decodeErrorFrame(r).restarted);
  ASSERT_EQ(a.value()->send(makeFrame(0x2, {2})), IoStatus::kOk);
  ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
  EXPECT_EQ(r.rawId(), 0x2U);
}

TEST(MockBus, FullTxQueueIsCountedNotSpunOn) {
  MockBus bus("bus0");
  auto a = bus.attach("a");
  auto b = bus.attach("b");
  ASSERT_TRUE(a && b);
  // Nobody pumps: the socket buffer fills up and send() reports it instead of waiting.
  uint64_t ok = 0, dropped = 0;
  for (int i = 0; i < 100000 && dropped == 0; ++i) {
    const IoStatus s = a.value()->send(makeFrame(0x5, {1, 2, 3, 4, 5, 6, 7, 8}));
    if (s == IoStatus::kOk)
      ++ok;
    else if (s == IoStatus::kWouldBlock || s == IoStatus::kNoBuffer)
      ++dropped;
    else
      FAIL() << toString(s);
  }
  EXPECT_GT(ok, 0U);
  EXPECT_EQ(dropped, 1U);
  EXPECT_EQ(a.value()->counters().tx_dropped.load(), 1U);
  EXPECT_EQ(a.value()->counters().tx.load(), ok);
}

TEST(MockBus, UnixPathEndpointsInOneProcess) {
  const std::string path = tmpPath("inproc.sock");
  MockBus bus("bus0");
  ASSERT_TRUE(bus.listen(path));
  auto x = CanSocket::open("mock:" + path, {});
  auto y = CanSocket::open("mock:" + path, {});
  ASSERT_TRUE(x) << x.error();
  ASSERT_TRUE(y) << y.error();
  EXPECT_TRUE(x.value()->isMock());
  bus.pump(0);
  ASSERT_EQ(x.value()->send(makeFrame(0x77, {7})), IoStatus::kOk);
  Frame r;
  ASSERT_EQ(receiveAfterPump(bus, *y.value(), r), IoStatus::kOk);
  EXPECT_EQ(r.rawId(), 0x77U);
  auto missing = CanSocket::open("mock:" + path + ".nope", {});
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("cannot connect to the mock bus broker"), std::string::npos);
  EXPECT_NE(missing.error().find("No such file or directory"), std::string::npos);
}

TEST(MockBus, EndpointInAnotherProcess) {
  const std::string path = tmpPath("xproc.sock");
  MockBus bus("bus0");
  ASSERT_TRUE(bus.listen(path));
  auto local = bus.attach("local");
  ASSERT_TRUE(local);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // Child: a separate process on the same bus answers 0x100 with 0x101 (+1 on the payload).
    auto s = CanSocket::open("mock:" + path, {});
    if (!s) _exit(10);
    Frame f;
    for (int i = 0; i < 2000; ++i) {
      if (s.value()->receive(f) == IoStatus::kOk && f.rawId() == 0x100) {
        Frame ans = makeFrame(0x101, {static_cast<uint8_t>(f.data[0] + 1)});
        _exit(s.value()->send(ans) == IoStatus::kOk ? 0 : 11);
      }
      ::usleep(5000);
    }
    _exit(12);
  }
  Frame r;
  bool answered = false;
  for (int i = 0; i < 4000 && !answered; ++i) {
    bus.pump(5);
    if (bus.endpoints() == 2 && i % 10 == 0) (void)local.value()->send(makeFrame(0x100, {41}));
    while (local.value()->receive(r) == IoStatus::kOk) {
      if (r.rawId() == 0x101) answered = true;
    }
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ASSERT_TRUE(answered);
  EXPECT_EQ(r.data[0], 42);
}

TEST(FrameLog, WritesCandumpLinesOfTheBusTraffic) {
  const std::string path = tmpPath("frames.log");
  ManualClock clock(5'000'000'000LL);
  {
    auto log = FrameLog::open(path);
    ASSERT_TRUE(log);
    MockBus bus("busX", clock);
    bus.setLog(log.value().get());
    auto a = bus.attach("a");
    auto b = bus.attach("b");
    ASSERT_TRUE(a && b);
    bus.pump(0);
    ASSERT_EQ(a.value()->send(makeFrame(0x001, {0x80, 0x00})), IoStatus::kOk);
    Frame r;
    ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
    clock.advance(250'000);
    bus.inject(makeBusOffFrame());
    ASSERT_EQ(receiveAfterPump(bus, *b.value(), r), IoStatus::kOk);
    log.value()->flush();
    EXPECT_EQ(log.value()->dropped(), 0U);
  }
  std::ifstream in(path);
  std::string l1, l2, l3;
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(l1, "(5.000000) busX 001#8000");
  EXPECT_EQ(l2, "(5.000250) busX 20000040#0000000000000000");
  EXPECT_FALSE(std::getline(in, l3));
  ::unlink(path.c_str());
}

TEST(SocketCan, RealVcanInterface) {
  if (!socketCanAvailable()) {
    GTEST_SKIP() << "this kernel has no SocketCAN (socket(PF_CAN) fails): cannot create vcan; "
                    "the mock bus tests cover the same frame I/O";
  }
  auto s = CanSocket::open("vcan0", {});
  if (!s) {
    GTEST_SKIP() << "no vcan0 interface (ip link add dev vcan0 type vcan && ip link set up vcan0): "
                 << s.error();
  }
  auto t = CanSocket::open("vcan0", {});
  ASSERT_TRUE(t) << t.error();
  ASSERT_EQ(s.value()->send(makeFrame(0x321, {1, 2})), IoStatus::kOk);
  Frame r;
  IoStatus st = IoStatus::kWouldBlock;
  for (int i = 0; i < 100 && st == IoStatus::kWouldBlock; ++i) {
    st = t.value()->receive(r);
    if (st == IoStatus::kWouldBlock) ::usleep(1000);
  }
  ASSERT_EQ(st, IoStatus::kOk);
  EXPECT_EQ(r.rawId(), 0x321U);
}

TEST(SocketCan, OpenErrorsNameTheInterface) {
  auto s = CanSocket::open("nosuchcan7", {});
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("nosuchcan7"), std::string::npos);
  auto longname = CanSocket::open("a_very_long_interface_name", {});
  ASSERT_FALSE(longname);
  EXPECT_NE(longname.error().find("1..15 characters"), std::string::npos);
}

}  // namespace
}  // namespace drift::comms::can
