#include "comms/dds/crc32.hpp"

#include <array>

namespace drift::comms::dds {

namespace {

constexpr uint32_t kPoly = 0x04C11DB7U;

constexpr std::array<uint32_t, 256> makeTable() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i << 24;
    for (int b = 0; b < 8; ++b)
      c = (c & 0x80000000U) ? (c << 1) ^ kPoly : (c << 1);
    t[i] = c;
  }
  return t;
}

constexpr std::array<uint32_t, 256> kTable = makeTable();

}  // namespace

uint32_t crc32Mpeg2(const uint8_t* data, size_t len, uint32_t crc) noexcept {
  for (size_t i = 0; i < len; ++i)
    crc = (crc << 8) ^ kTable[((crc >> 24) ^ data[i]) & 0xFFU];
  return crc;
}

// RT-safe
uint32_t crc32UnitreeWords(const uint32_t* words, size_t count) noexcept {
  uint32_t crc = 0xFFFFFFFFU;
  for (size_t i = 0; i < count; ++i) {
    const uint32_t w = words[i];
    // Most significant byte first: the byte-swapped view of a little-endian word.
    crc = (crc << 8) ^ kTable[((crc >> 24) ^ (w >> 24)) & 0xFFU];
    crc = (crc << 8) ^ kTable[((crc >> 24) ^ (w >> 16)) & 0xFFU];
    crc = (crc << 8) ^ kTable[((crc >> 24) ^ (w >> 8)) & 0xFFU];
    crc = (crc << 8) ^ kTable[((crc >> 24) ^ w) & 0xFFU];
  }
  return crc;
}

}  // namespace drift::comms::dds
