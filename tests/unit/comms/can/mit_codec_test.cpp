// MIT mini-cheetah codec: hand-computed frame vectors, round trips, saturation, special frames.
#include "comms/can/mit_codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace drift::comms::can::mit {
namespace {

Range ak80() {  // p +-12.5 rad, v +-50 rad/s, kp 0..500, kd 0..5, t +-18 Nm
  return Range{};
}

std::array<uint8_t, 8> bytes(const Frame& f) {
  std::array<uint8_t, 8> b{};
  for (size_t i = 0; i < 8; ++i)
    b[i] = f.data[i];
  return b;
}

TEST(MitCodec, ZeroCommandVector) {
  // p: (0 + 12.5) * 65535 / 25 = 32767.5 -> 32768 = 0x8000; v: 2047.5 -> 0x800; t: 0x800.
  Frame f;
  ASSERT_TRUE(packCommand(1, Command{0, 0, 0, 0, 0}, ak80(), f));
  EXPECT_EQ(f.id, 1U);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(bytes(f), (std::array<uint8_t, 8>{0x80, 0x00, 0x80, 0x00, 0x00, 0x00, 0x08, 0x00}));
}

TEST(MitCodec, MixedCommandVector) {
  // p = 1.0: 13.5 * 65535 / 25 = 35388.9 -> 35389 = 0x8A3D
  // v = -2.0: 48 * 4095 / 100 = 1965.6 -> 1966 = 0x7AE
  // kp = 50: 50 * 4095 / 500 = 409.5 -> 410 = 0x19A
  // kd = 1.0: 4095 / 5 = 819 = 0x333
  // t = 3.0: 21 * 4095 / 36 = 2388.75 -> 2389 = 0x955
  Frame f;
  ASSERT_TRUE(packCommand(0x23, Command{1.0, -2.0, 50.0, 1.0, 3.0}, ak80(), f));
  EXPECT_EQ(f.id, 0x23U);
  EXPECT_EQ(bytes(f), (std::array<uint8_t, 8>{0x8A, 0x3D, 0x7A, 0xE1, 0x9A, 0x33, 0x39, 0x55}));
}

TEST(MitCodec, FieldConversionEndpoints) {
  EXPECT_EQ(toUint(-12.5, -12.5, 12.5, 16), 0U);
  EXPECT_EQ(toUint(12.5, -12.5, 12.5, 16), 0xFFFFU);
  EXPECT_EQ(toUint(0.0, 0.0, 500.0, 12), 0U);
  EXPECT_EQ(toUint(500.0, 0.0, 500.0, 12), 0xFFFU);
  EXPECT_DOUBLE_EQ(fromUint(0, -18.0, 18.0, 12), -18.0);
  EXPECT_DOUBLE_EQ(fromUint(0xFFF, -18.0, 18.0, 12), 18.0);
}

TEST(MitCodec, SaturatesBeyondRangesWithoutWrapping) {
  const Range r = ak80();
  // Values far outside every range, including ones that would overflow an integer cast.
  Frame hi, lo;
  ASSERT_TRUE(packCommand(1, Command{1e30, 1e12, 1e9, 77.0, 5e10}, r, hi));
  ASSERT_TRUE(packCommand(1, Command{-1e30, -1e12, -3.0, -1.0, -5e10}, r, lo));
  const auto h = unpackCommand(hi, r);
  const auto l = unpackCommand(lo, r);
  ASSERT_TRUE(h && l);
  EXPECT_DOUBLE_EQ(h->p, 12.5);
  EXPECT_DOUBLE_EQ(h->v, 50.0);
  EXPECT_DOUBLE_EQ(h->kp, 500.0);
  EXPECT_DOUBLE_EQ(h->kd, 5.0);
  EXPECT_DOUBLE_EQ(h->t, 18.0);
  EXPECT_DOUBLE_EQ(l->p, -12.5);
  EXPECT_DOUBLE_EQ(l->v, -50.0);
  EXPECT_DOUBLE_EQ(l->kp, 0.0);
  EXPECT_DOUBLE_EQ(l->kd, 0.0);
  EXPECT_DOUBLE_EQ(l->t, -18.0);
  EXPECT_EQ(saturatedFields(Command{1e30, 1e12, 1e9, 77.0, 5e10}, r), 5);
  EXPECT_EQ(saturatedFields(Command{12.5, -50.0, 0.0, 5.0, 18.0}, r), 0);  // at the ranges
  EXPECT_EQ(saturatedFields(Command{12.5000001, 0, 0, 0, 0}, r), 1);
  // At exactly the range ends: the extreme counts, no saturation artefacts.
  Frame at;
  ASSERT_TRUE(packCommand(1, Command{-12.5, 50.0, 0.0, 0.0, -18.0}, r, at));
  EXPECT_EQ(bytes(at), (std::array<uint8_t, 8>{0x00, 0x00, 0xFF, 0xF0, 0x00, 0x00, 0x00, 0x00}));
}

TEST(MitCodec, RefusesNonFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Frame f = makeFrame(0x7, {1, 2, 3});
  EXPECT_FALSE(packCommand(1, Command{nan, 0, 0, 0, 0}, ak80(), f));
  EXPECT_FALSE(packCommand(1, Command{0, inf, 0, 0, 0}, ak80(), f));
  EXPECT_FALSE(packCommand(1, Command{0, 0, -inf, 0, 0}, ak80(), f));
  EXPECT_FALSE(packCommand(1, Command{0, 0, 0, nan, 0}, ak80(), f));
  EXPECT_FALSE(packCommand(1, Command{0, 0, 0, 0, inf}, ak80(), f));
  EXPECT_EQ(f.id, 0x7U);  // untouched
  EXPECT_EQ(f.len, 3);
  EXPECT_EQ(toUint(std::numeric_limits<double>::quiet_NaN(), -1.0, 1.0, 12), 0U);
}

TEST(MitCodec, RoundTripWithinOneQuantum) {
  const Range r = ak80();
  const double qp = 25.0 / 65535, qv = 100.0 / 4095, qkp = 500.0 / 4095, qkd = 5.0 / 4095,
               qt = 36.0 / 4095;
  for (int i = 0; i <= 200; ++i) {
    const double s = -1.0 + 0.01 * i;
    const Command c{12.5 * s, 50.0 * s, 250.0 * (s + 1.0), 2.5 * (s + 1.0), 18.0 * s};
    Frame f;
    ASSERT_TRUE(packCommand(5, c, r, f));
    const auto d = unpackCommand(f, r);
    ASSERT_TRUE(d);
    EXPECT_LE(std::abs(d->p - c.p), qp / 2 + 1e-12);
    EXPECT_LE(std::abs(d->v - c.v), qv / 2 + 1e-12);
    EXPECT_LE(std::abs(d->kp - c.kp), qkp / 2 + 1e-12);
    EXPECT_LE(std::abs(d->kd - c.kd), qkd / 2 + 1e-12);
    EXPECT_LE(std::abs(d->t - c.t), qt / 2 + 1e-12);
    // Re-packing the decoded values gives the same bytes (the codec is idempotent).
    Frame g;
    ASSERT_TRUE(packCommand(5, *d, r, g));
    EXPECT_EQ(bytes(f), bytes(g));
  }
}

TEST(MitCodec, SpecialFrames) {
  const struct {
    Special s;
    uint8_t last;
  } cases[] = {{Special::kEnter, 0xFC},
               {Special::kExit, 0xFD},
               {Special::kZero, 0xFE},
               {Special::kClearError, 0xFB}};
  for (const auto& c : cases) {
    const Frame f = specialFrame(0x11, c.s);
    EXPECT_EQ(f.id, 0x11U);
    EXPECT_EQ(bytes(f), (std::array<uint8_t, 8>{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, c.last}));
    ASSERT_TRUE(asSpecial(f));
    EXPECT_EQ(*asSpecial(f), c.s);
    EXPECT_FALSE(unpackCommand(f, ak80()));  // never decoded as a command
  }
  Frame other = specialFrame(1, Special::kEnter);
  other.data[7] = 0xFA;
  EXPECT_FALSE(asSpecial(other));
  other = specialFrame(1, Special::kEnter);
  other.data[3] = 0xFE;
  EXPECT_FALSE(asSpecial(other));
  other = specialFrame(1, Special::kEnter);
  other.len = 7;
  EXPECT_FALSE(asSpecial(other));
}

TEST(MitCodec, CommandNeverAliasesASpecialFrame) {
  const Range r = ak80();
  // Torque counts FFB..FFE with every other field at its maximum would read as a special frame.
  for (uint32_t tc = 0xFFB; tc <= 0xFFE; ++tc) {
    Frame f;
    ASSERT_TRUE(packCommand(1, Command{12.5, 50.0, 500.0, 5.0, fromUint(tc, -18, 18, 12)}, r, f));
    EXPECT_FALSE(asSpecial(f)) << std::hex << tc;
    EXPECT_EQ(f.data[7], 0xFA);
    EXPECT_EQ(f.data[6] & 0x0F, 0x0F);
  }
  Frame all;
  ASSERT_TRUE(packCommand(1, Command{12.5, 50.0, 500.0, 5.0, 18.0}, r, all));
  EXPECT_EQ(bytes(all), (std::array<uint8_t, 8>{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}));
}

TEST(MitCodec, Cheetah6ReplyVector) {
  const Range r = ak80();
  Frame f;
  ASSERT_TRUE(packReply(0, Reply{1, 0.0, 0.0, 0.0, 0, 0, 0}, r, f));
  EXPECT_EQ(f.id, 0U);
  ASSERT_EQ(f.len, 6);
  const uint8_t want[6] = {0x01, 0x80, 0x00, 0x80, 0x08, 0x00};
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(f.data[static_cast<size_t>(i)], want[i]) << i;

  // Parsing a hand-written reply: p = 0x8A3D, v = 0x7AE, t = 0x955.
  const Frame in = makeFrame(0, {0x07, 0x8A, 0x3D, 0x7A, 0xE9, 0x55});
  const auto rep = parseReply(in, r);
  ASSERT_TRUE(rep);
  EXPECT_EQ(rep->id, 7);
  EXPECT_DOUBLE_EQ(rep->p, -12.5 + 35389.0 * 25.0 / 65535.0);
  EXPECT_DOUBLE_EQ(rep->v, -50.0 + 1966.0 * 100.0 / 4095.0);
  EXPECT_DOUBLE_EQ(rep->t, -18.0 + 2389.0 * 36.0 / 4095.0);
  EXPECT_EQ(rep->error, 0);
  EXPECT_FALSE(parseReply(makeFrame(0, {0x07, 0x8A, 0x3D}), r));        // truncated
  EXPECT_FALSE(parseReply(makeFrame(0, {1, 2, 3, 4, 5, 6, 7, 8}), r));  // wrong length
}

TEST(MitCodec, CubeMarsAndDamiaoReplies) {
  Range cm = ak80();
  cm.reply = ReplyFormat::kCubeMars8;
  const auto a = parseReply(makeFrame(0, {0x02, 0x80, 0x00, 0x80, 0x08, 0x00, 0xF6, 0x02}), cm);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->id, 2);
  EXPECT_EQ(a->temperature, -10);
  EXPECT_EQ(a->error, 2);
  EXPECT_STREQ(errorText(cm.reply, 2), "overcurrent");
  EXPECT_TRUE(isFaultCode(cm.reply, 2));
  EXPECT_FALSE(isFaultCode(cm.reply, 0));

  Range dm = ak80();
  dm.reply = ReplyFormat::kDamiao8;
  Frame f;
  ASSERT_TRUE(packReply(0x10, Reply{3, 0.0, 0.0, 0.0, 41, 52, 0xA}, dm, f));
  EXPECT_EQ(f.id, 0x10U);
  ASSERT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 0xA3);  // id 3 in the low nibble, error 0xA in the high nibble
  EXPECT_EQ(f.data[6], 41);
  EXPECT_EQ(f.data[7], 52);
  EXPECT_EQ(*replyMotorId(f, dm.reply), 3);
  const auto d = parseReply(f, dm);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->id, 3);
  EXPECT_EQ(d->error, 0xA);
  EXPECT_TRUE(isFaultCode(dm.reply, 0xA));
  EXPECT_FALSE(isFaultCode(dm.reply, 0x1));  // "enabled"
  EXPECT_STREQ(errorText(dm.reply, 0xD), "communication lost (motor watchdog)");
}

}  // namespace
}  // namespace drift::comms::can::mit
