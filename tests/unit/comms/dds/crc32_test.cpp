// Unitree CRC-32: vectors computed independently (CRC-32/MPEG-2 check value; a bit-by-bit
// reference in the form Unitree documents), little-endian word order, and detection of every
// single-bit flip in a full LowCmd_.

#include "comms/dds/crc32.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "unitree_hg.h"

namespace drift::comms::dds {
namespace {

// Bit-serial reference: shift the register, XOR the polynomial when the top bit falls out,
// and XOR it again for each set data bit (MSB first).
uint32_t referenceWords(const std::vector<uint32_t>& words) {
  uint32_t crc = 0xFFFFFFFFU;
  for (uint32_t w : words) {
    for (uint32_t bit = 0x80000000U; bit != 0; bit >>= 1) {
      const bool top = (crc & 0x80000000U) != 0;
      crc <<= 1;
      if (top) crc ^= 0x04C11DB7U;
      if (w & bit) crc ^= 0x04C11DB7U;
    }
  }
  return crc;
}

TEST(Crc32, Mpeg2CheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(crc32Mpeg2(reinterpret_cast<const uint8_t*>(s), 9), 0x0376E6E7U);
}

TEST(Crc32, FixedWordVectors) {
  EXPECT_EQ(crc32UnitreeWords(nullptr, 0), 0xFFFFFFFFU);
  const uint32_t zero = 0, ones = 0xFFFFFFFFU;
  EXPECT_EQ(crc32UnitreeWords(&zero, 1), 0xC704DD7BU);
  EXPECT_EQ(crc32UnitreeWords(&ones, 1), 0x00000000U);
  const uint32_t one_two[2] = {1, 2};
  EXPECT_EQ(crc32UnitreeWords(one_two, 2), 0x298BE7BAU);
  // Words whose big-endian bytes spell "12345678": equal to CRC-32/MPEG-2 of that string.
  const uint32_t ascii[2] = {0x31323334U, 0x35363738U};
  EXPECT_EQ(crc32UnitreeWords(ascii, 2), 0x49E3C2FBU);
}

TEST(Crc32, WordsEqualMpeg2OverByteSwappedWordsAndReference) {
  std::mt19937 rng(42);
  for (int len = 1; len < 64; ++len) {
    std::vector<uint32_t> w(len);
    for (auto& x : w)
      x = static_cast<uint32_t>(rng());
    std::vector<uint8_t> swapped;
    for (uint32_t x : w) {
      swapped.push_back(static_cast<uint8_t>(x >> 24));
      swapped.push_back(static_cast<uint8_t>(x >> 16));
      swapped.push_back(static_cast<uint8_t>(x >> 8));
      swapped.push_back(static_cast<uint8_t>(x));
    }
    const uint32_t c = crc32UnitreeWords(w.data(), w.size());
    EXPECT_EQ(c, crc32Mpeg2(swapped.data(), swapped.size())) << "len " << len;
    EXPECT_EQ(c, referenceWords(w)) << "len " << len;
  }
}

struct Tiny {
  uint8_t a, b, c, d;
  uint8_t e, f, g, h;
  uint32_t crc;
};

TEST(Crc32, StructIsReadAsLittleEndianWords) {
  Tiny t{};
  std::memcpy(&t, "12345678", 8);
  // In memory "1234" is the little-endian word 0x34333231: the CRC sees bytes "4321" "8765".
  EXPECT_EQ(unitreeCrc(t), 0xFEFC54F9U);
  const uint8_t swapped[8] = {'4', '3', '2', '1', '8', '7', '6', '5'};
  EXPECT_EQ(unitreeCrc(t), crc32Mpeg2(swapped, 8));
}

TEST(Crc32, EverySingleBitFlipInLowCmdIsDetected) {
  unitree_hg_msg_dds__LowCmd_ cmd;
  std::memset(&cmd, 0, sizeof(cmd));
  std::mt19937 rng(7);
  for (auto& m : cmd.motor_cmd) {
    m.mode = 1;
    m.q = static_cast<float>(rng() % 1000) / 100.0F;
    m.kp = 40.0F;
  }
  const uint32_t good = unitreeCrc(cmd);
  auto* bytes = reinterpret_cast<uint8_t*>(&cmd);
  const size_t covered = sizeof(cmd) - sizeof(cmd.crc);
  size_t flips = 0;
  for (size_t i = 0; i < covered; ++i) {
    for (int b = 0; b < 8; ++b) {
      bytes[i] ^= static_cast<uint8_t>(1U << b);
      ASSERT_NE(unitreeCrc(cmd), good) << "flip of bit " << b << " of byte " << i << " undetected";
      bytes[i] ^= static_cast<uint8_t>(1U << b);
      ++flips;
    }
  }
  EXPECT_EQ(flips, covered * 8);
  EXPECT_EQ(unitreeCrc(cmd), good);
  // Two-bit bursts too (CRC-32 detects all bursts up to 32 bits).
  for (size_t i = 0; i + 1 < covered; i += 7) {
    bytes[i] ^= 0x80;
    bytes[i + 1] ^= 0x01;
    EXPECT_NE(unitreeCrc(cmd), good);
    bytes[i] ^= 0x80;
    bytes[i + 1] ^= 0x01;
  }
}

}  // namespace
}  // namespace drift::comms::dds
