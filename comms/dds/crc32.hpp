#pragma once
// CRC-32 as Unitree's low-level DDS messages use it: polynomial 0x04C11DB7, initial value
// 0xFFFFFFFF, no reflection, no final XOR (CRC-32/MPEG-2), fed with each little-endian 32-bit
// word of the in-memory struct most-significant bit first, over every word before `crc`.
// Equivalently: CRC-32/MPEG-2 over the byte stream with every 4-byte word byte-swapped.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace drift::comms::dds {

// CRC-32/MPEG-2 over bytes (check value for "123456789" is 0x0376E6E7).
uint32_t crc32Mpeg2(const uint8_t* data, size_t len, uint32_t crc = 0xFFFFFFFFU) noexcept;

// Unitree form over 32-bit words (each word fed MSB first). RT-safe.
uint32_t crc32UnitreeWords(const uint32_t* words, size_t count) noexcept;

// CRC of a Unitree message struct whose last member is `uint32_t crc`: covers all words before
// it. The struct must be zero-initialised (padding included) before its fields are set.
template <typename Msg>
uint32_t unitreeCrc(const Msg& msg) noexcept {
  static_assert(std::is_trivially_copyable_v<Msg>);
  static_assert(sizeof(Msg) % 4 == 0 && offsetof(Msg, crc) == sizeof(Msg) - 4,
                "crc must be the last 32-bit word of the struct");
  constexpr size_t kWords = sizeof(Msg) / 4 - 1;
  uint32_t words[kWords];
  std::memcpy(words, &msg, sizeof(words));
  return crc32UnitreeWords(words, kWords);
}

}  // namespace drift::comms::dds
