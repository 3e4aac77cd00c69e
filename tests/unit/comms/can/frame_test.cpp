// Frame conversions, candump log format, error-frame decoding.
#include <gtest/gtest.h>
#include <linux/can/error.h>

#include "comms/can/bus_error.hpp"
#include "comms/can/frame.hpp"

namespace drift::comms::can {
namespace {

TEST(Candump, ClassicFrames) {
  const Frame f = makeFrame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
  EXPECT_EQ(formatCandump(1'436'509'052'249'713'000LL, "can0", f),
            "(1436509052.249713) can0 123#DEADBEEF");
  EXPECT_EQ(formatCandump(12'000'500'000LL, "bus0", makeFrame(0x80, {})), "(12.000500) bus0 080#");
  Frame eff = makeFrame(0, {0x01});
  eff.id = 0x1ABCDEF0U | CAN_EFF_FLAG;
  EXPECT_EQ(formatCandump(0, "x", eff), "(0.000000) x 1ABCDEF0#01");
  Frame rtr = makeFrame(0x7FF, {});
  rtr.id |= CAN_RTR_FLAG;
  EXPECT_EQ(formatCandump(0, "x", rtr), "(0.000000) x 7FF#R");
}

TEST(Candump, FdAndErrorFrames) {
  Frame fd;
  fd.id = 0x42;
  fd.fd = true;
  fd.flags = CANFD_BRS;
  fd.len = 12;
  for (uint8_t i = 0; i < 12; ++i)
    fd.data[i] = i;
  EXPECT_EQ(formatCandump(0, "can1", fd), "(0.000000) can1 042##1000102030405060708090A0B");
  EXPECT_EQ(formatCandump(0, "can1", makeBusOffFrame()),
            "(0.000000) can1 20000040#0000000000000000");
}

TEST(Candump, ParseRoundTrip) {
  Frame fd;
  fd.id = 0x42;
  fd.fd = true;
  fd.flags = 1;
  fd.len = 16;
  fd.data[15] = 0x99;
  Frame eff = makeFrame(0, {1, 2});
  eff.id = 0x18FF0001U | CAN_EFF_FLAG;
  const Frame frames[] = {makeFrame(0x001, {0x7F, 0xFF, 0x7F, 0xF0, 0, 0, 0x07, 0xFF}),
                          makeFrame(0x080, {}),
                          fd,
                          eff,
                          makeBusOffFrame(),
                          makeControllerFrame(0x30, 136, 2)};
  for (const Frame& f : frames) {
    const std::string line = formatCandump(3'000'001'000LL, "bus1", f);
    const auto p = parseCandump(line + "\n");
    ASSERT_TRUE(p) << line;
    EXPECT_EQ(p->stamp_ns, 3'000'001'000LL);
    EXPECT_EQ(p->iface, "bus1");
    EXPECT_TRUE(p->frame == f) << line;
  }
  EXPECT_FALSE(parseCandump("garbage"));
  EXPECT_FALSE(parseCandump("(1.0) can0 12#00"));                   // 2-digit id
  EXPECT_FALSE(parseCandump("(1.0) can0 123#0"));                   // odd nibble count
  EXPECT_FALSE(parseCandump("(1.0) can0 123#001122334455667788"));  // 9 bytes classic
}

TEST(Candump, FormatNeverOverflowsTheBuffer) {
  Frame fd;
  fd.fd = true;
  fd.len = 64;
  fd.id = 1;
  char small[20];
  EXPECT_EQ(formatCandump(small, sizeof(small), 1, "can0", fd), 0U);
  EXPECT_EQ(small[0], '\0');
  char big[256];
  EXPECT_GT(formatCandump(big, sizeof(big), 1, "can0", fd), 128U);
}

TEST(BusError, DecodeControllerStates) {
  const BusErrorInfo off = decodeErrorFrame(makeBusOffFrame());
  EXPECT_TRUE(off.bus_off);
  EXPECT_FALSE(off.error_passive);
  EXPECT_TRUE(decodeErrorFrame(makeRestartedFrame()).restarted);
  const BusErrorInfo pas = decodeErrorFrame(makeControllerFrame(CAN_ERR_CRTL_TX_PASSIVE, 136, 4));
  EXPECT_TRUE(pas.error_passive);
  EXPECT_FALSE(pas.warning);
  EXPECT_TRUE(pas.has_counters);
  EXPECT_EQ(pas.tx_errors, 136);
  EXPECT_EQ(pas.rx_errors, 4);
  const BusErrorInfo warn = decodeErrorFrame(makeControllerFrame(CAN_ERR_CRTL_RX_WARNING, 0, 97));
  EXPECT_TRUE(warn.warning);
  EXPECT_TRUE(decodeErrorFrame(makeControllerFrame(CAN_ERR_CRTL_ACTIVE, 0, 0)).back_to_active);
  EXPECT_FALSE(decodeErrorFrame(makeFrame(0x40, {1})).bus_off);  // a data frame with id 0x40

  BusState s = BusState::kErrorActive;
  s = nextBusState(s, warn);
  EXPECT_EQ(s, BusState::kWarning);
  s = nextBusState(s, pas);
  EXPECT_EQ(s, BusState::kErrorPassive);
  s = nextBusState(s, warn);
  EXPECT_EQ(s, BusState::kErrorPassive);  // a warning does not lower passive
  s = nextBusState(s, off);
  EXPECT_EQ(s, BusState::kBusOff);
  s = nextBusState(s, decodeErrorFrame(makeRestartedFrame()));
  EXPECT_EQ(s, BusState::kErrorActive);
  EXPECT_EQ(describe(pas), "error-passive (tx errors 136, rx errors 4)");
  EXPECT_EQ(describe(off), "bus-off");
}

}  // namespace
}  // namespace drift::comms::can
