// CiA 301 / 402 codec vectors and the drive state machine transitions.
#include "comms/can/cia402.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace drift::comms::can::cia402 {
namespace {

std::vector<uint8_t> payload(const Frame& f) {
  return {f.data.begin(), f.data.begin() + f.len};
}

TEST(Cia402Codec, NmtSyncHeartbeatVectors) {
  const Frame start = nmtFrame(NmtCommand::kStart, 5);
  EXPECT_EQ(start.id, 0x000U);
  EXPECT_EQ(payload(start), (std::vector<uint8_t>{0x01, 0x05}));
  EXPECT_EQ(payload(nmtFrame(NmtCommand::kResetNode, 0)), (std::vector<uint8_t>{0x81, 0x00}));
  EXPECT_EQ(payload(nmtFrame(NmtCommand::kPreOperational, 9)), (std::vector<uint8_t>{0x80, 0x09}));
  const Frame sync = syncFrame();
  EXPECT_EQ(sync.id, 0x080U);
  EXPECT_EQ(sync.len, 0);
  const Frame hb = heartbeatFrame(5, NmtState::kOperational);
  EXPECT_EQ(hb.id, 0x705U);
  EXPECT_EQ(payload(hb), (std::vector<uint8_t>{0x05}));
  EXPECT_EQ(*parseHeartbeat(hb, 5), NmtState::kOperational);
  EXPECT_FALSE(parseHeartbeat(hb, 6));  // another node's heartbeat
  EXPECT_EQ(*parseHeartbeat(makeFrame(0x705, {0x7F}), 5), NmtState::kPreOperational);
  EXPECT_FALSE(parseHeartbeat(makeFrame(0x705, {0x33}), 5));
}

TEST(Cia402Codec, PdoVectors) {
  // RPDO1: controlword 0x000F, target 100000 = 0x000186A0, little endian.
  const Frame r = packRpdo1(5, Rpdo1{0x000F, 100000});
  EXPECT_EQ(r.id, 0x205U);
  EXPECT_EQ(payload(r), (std::vector<uint8_t>{0x0F, 0x00, 0xA0, 0x86, 0x01, 0x00}));
  const auto rp = parseRpdo1(r);
  ASSERT_TRUE(rp);
  EXPECT_EQ(rp->controlword, 0x000F);
  EXPECT_EQ(rp->target_position, 100000);
  // TPDO1: statusword "operation enabled, target reached" 0x0437, position -1.
  const Frame t1 = packTpdo1(5, Tpdo1{0x0437, -1});
  EXPECT_EQ(t1.id, 0x185U);
  EXPECT_EQ(payload(t1), (std::vector<uint8_t>{0x37, 0x04, 0xFF, 0xFF, 0xFF, 0xFF}));
  EXPECT_EQ(parseTpdo1(t1)->position, -1);
  // TPDO2: velocity -2 counts/s, torque 500 per mille.
  const Frame t2 = packTpdo2(5, Tpdo2{-2, 500});
  EXPECT_EQ(t2.id, 0x285U);
  EXPECT_EQ(payload(t2), (std::vector<uint8_t>{0xFE, 0xFF, 0xFF, 0xFF, 0xF4, 0x01}));
  EXPECT_EQ(parseTpdo2(t2)->velocity, -2);
  EXPECT_EQ(parseTpdo2(t2)->torque_permille, 500);
  EXPECT_FALSE(parseTpdo1(makeFrame(0x185, {0x37, 0x04, 0x00})));
}

TEST(Cia402Codec, SdoAndEmcyVectors) {
  const Frame w = packSdoWrite(5, SdoWrite{kModesOfOperation, 0, kModeCsp, 1});
  EXPECT_EQ(w.id, 0x605U);
  EXPECT_EQ(payload(w), (std::vector<uint8_t>{0x2F, 0x60, 0x60, 0x00, 0x08, 0x00, 0x00, 0x00}));
  const auto pw = parseSdoWrite(w);
  ASSERT_TRUE(pw);
  EXPECT_EQ(pw->index, 0x6060);
  EXPECT_EQ(pw->size, 1);
  EXPECT_EQ(pw->value, 8U);
  const Frame ack = packSdoWriteAck(5, 0x6060, 0);
  EXPECT_EQ(ack.id, 0x585U);
  EXPECT_EQ(payload(ack), (std::vector<uint8_t>{0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(parseSdoResponse(ack, 0x6060, 0, nullptr), std::optional<bool>(true));
  uint32_t code = 0;
  EXPECT_EQ(parseSdoResponse(packSdoAbort(5, 0x6060, 0, 0x06090030), 0x6060, 0, &code),
            std::optional<bool>(false));
  EXPECT_EQ(code, 0x06090030U);
  EXPECT_FALSE(parseSdoResponse(ack, 0x6061, 0, nullptr));  // another object

  const Frame e = packEmcy(5, Emcy{0x8611, 0x20, {1, 2, 3, 4, 5}});
  EXPECT_EQ(e.id, 0x085U);
  EXPECT_EQ(payload(e), (std::vector<uint8_t>{0x11, 0x86, 0x20, 1, 2, 3, 4, 5}));
  const auto pe = parseEmcy(e);
  ASSERT_TRUE(pe);
  EXPECT_EQ(pe->code, 0x8611);
  EXPECT_EQ(pe->error_register, 0x20);
  EXPECT_STREQ(emcyText(0x8611), "following error");
  EXPECT_STREQ(emcyText(0x2310), "continuous overcurrent");
  EXPECT_STREQ(emcyText(0x2399), "current");  // by class
  EXPECT_STREQ(emcyText(0x0000), "error reset / no error");
}

TEST(Cia402Statusword, DecodeEveryState) {
  EXPECT_EQ(decodeStatusword(0x0000), DriveState::kNotReadyToSwitchOn);
  EXPECT_EQ(decodeStatusword(0x0040), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(decodeStatusword(0x0021), DriveState::kReadyToSwitchOn);
  EXPECT_EQ(decodeStatusword(0x0031), DriveState::kReadyToSwitchOn);
  EXPECT_EQ(decodeStatusword(0x0023), DriveState::kSwitchedOn);
  EXPECT_EQ(decodeStatusword(0x0027), DriveState::kOperationEnabled);
  EXPECT_EQ(decodeStatusword(0x0637), DriveState::kOperationEnabled);  // + remote, target reached
  EXPECT_EQ(decodeStatusword(0x0007), DriveState::kQuickStopActive);
  EXPECT_EQ(decodeStatusword(0x000F), DriveState::kFaultReactionActive);
  EXPECT_EQ(decodeStatusword(0x0008), DriveState::kFault);
  EXPECT_EQ(decodeStatusword(0x0088), DriveState::kFault);  // + warning
  for (int s = 0; s <= static_cast<int>(DriveState::kFault); ++s) {
    const auto st = static_cast<DriveState>(s);
    EXPECT_EQ(decodeStatusword(encodeStatusword(st, true, true)), st) << toString(st);
  }
}

TEST(Cia402StateMachine, EnableSequenceAndDisable) {
  DriveStateMachine d;
  EXPECT_EQ(d.state(), DriveState::kNotReadyToSwitchOn);
  d.applyControlword(kCwShutdown);  // ignored until power-up completes
  EXPECT_EQ(d.state(), DriveState::kNotReadyToSwitchOn);
  d.powerUp();
  EXPECT_EQ(d.state(), DriveState::kSwitchOnDisabled);
  d.applyControlword(kCwSwitchOn);  // not allowed from switch on disabled
  EXPECT_EQ(d.state(), DriveState::kSwitchOnDisabled);
  d.applyControlword(kCwShutdown);
  EXPECT_EQ(d.state(), DriveState::kReadyToSwitchOn);
  d.applyControlword(kCwSwitchOn);
  EXPECT_EQ(d.state(), DriveState::kSwitchedOn);
  d.applyControlword(kCwEnableOperation);
  EXPECT_EQ(d.state(), DriveState::kOperationEnabled);
  d.applyControlword(kCwDisableOperation);
  EXPECT_EQ(d.state(), DriveState::kSwitchedOn);
  d.applyControlword(kCwEnableOperation);
  d.applyControlword(kCwShutdown);
  EXPECT_EQ(d.state(), DriveState::kReadyToSwitchOn);
  d.applyControlword(kCwEnableOperation);  // 3 + 4 in one step
  EXPECT_EQ(d.state(), DriveState::kOperationEnabled);
  d.applyControlword(kCwQuickStop);
  EXPECT_EQ(d.state(), DriveState::kQuickStopActive);
  d.applyControlword(kCwDisableVoltage);
  EXPECT_EQ(d.state(), DriveState::kSwitchOnDisabled);
}

TEST(Cia402StateMachine, FaultResetNeedsARisingEdgeOfBit7) {
  DriveStateMachine d;
  d.powerUp();
  d.applyControlword(kCwShutdown);
  d.applyControlword(kCwEnableOperation);
  ASSERT_TRUE(d.enabled());
  d.raiseFault();
  EXPECT_EQ(d.state(), DriveState::kFaultReactionActive);
  d.applyControlword(kCwFaultReset);  // no effect during the fault reaction
  EXPECT_EQ(d.state(), DriveState::kFaultReactionActive);
  d.completeFaultReaction();
  EXPECT_EQ(d.state(), DriveState::kFault);
  d.applyControlword(kCwEnableOperation);
  EXPECT_EQ(d.state(), DriveState::kFault);
  d.applyControlword(kCwFaultReset);  // bit 7 low (0x000F) -> high: the edge resets the fault
  EXPECT_EQ(d.state(), DriveState::kSwitchOnDisabled);
  d.raiseFault();
  d.completeFaultReaction();
  d.applyControlword(kCwFaultReset);  // bit 7 still high from before: no edge
  EXPECT_EQ(d.state(), DriveState::kFault);
  d.applyControlword(kCwDisableVoltage);
  d.applyControlword(kCwFaultReset);
  EXPECT_EQ(d.state(), DriveState::kSwitchOnDisabled);
}

TEST(Cia402Host, NextControlwordWalksToOperationEnabled) {
  DriveStateMachine d;
  d.powerUp();
  uint16_t cw = 0;
  for (int i = 0; i < 5 && !d.enabled(); ++i) {
    cw = nextControlword(d.state(), true, cw);
    d.applyControlword(cw);
  }
  EXPECT_TRUE(d.enabled());
  // From fault: alternates 0x0080 and 0x0000 so that the drive sees an edge.
  EXPECT_EQ(nextControlword(DriveState::kFault, true, 0x000F), kCwFaultReset);
  EXPECT_EQ(nextControlword(DriveState::kFault, true, kCwFaultReset), kCwDisableVoltage);
  EXPECT_EQ(nextControlword(DriveState::kFault, false, 0), kCwDisableVoltage);  // no auto reset
  EXPECT_EQ(nextControlword(DriveState::kOperationEnabled, false, 0x000F), kCwShutdown);
}

TEST(Cia402, SdoUploadOf603FRoundTripsAndAborts) {
  const Frame req = packSdoRead(3, kErrorCode, 0);
  EXPECT_EQ(req.rawId(), 0x603U);
  ASSERT_EQ(req.len, 8);
  EXPECT_EQ(req.data[0], 0x40);  // initiate upload
  EXPECT_EQ(req.data[1], 0x3F);
  EXPECT_EQ(req.data[2], 0x60);
  uint16_t index = 0;
  uint8_t sub = 9;
  ASSERT_TRUE(isSdoRead(req, &index, &sub));
  EXPECT_EQ(index, kErrorCode);
  EXPECT_EQ(sub, 0);
  const Frame resp = packSdoReadResponse(3, kErrorCode, 0, 0x3210, 2);
  EXPECT_EQ(resp.rawId(), 0x583U);
  EXPECT_EQ(resp.data[0], 0x4B);  // expedited, size indicated, 2 bytes
  uint32_t value = 0, abort = 0;
  EXPECT_EQ(parseSdoUpload(resp, kErrorCode, 0, &value, &abort), std::optional<bool>(true));
  EXPECT_EQ(value, 0x3210U);
  const Frame ab = packSdoAbort(3, kErrorCode, 0, 0x06020000);
  EXPECT_EQ(parseSdoUpload(ab, kErrorCode, 0, &value, &abort), std::optional<bool>(false));
  EXPECT_EQ(abort, 0x06020000U);
  EXPECT_FALSE(parseSdoUpload(resp, kModesOfOperation, 0, &value, &abort).has_value());
  EXPECT_FALSE(isSdoRead(packSdoWrite(3, {kModesOfOperation, 0, kModeCsp, 1}), &index, &sub));
}

}  // namespace
}  // namespace drift::comms::can::cia402
