#pragma once
// MCAP wire primitives shared by the writer and the reader (https://mcap.dev/spec): opcodes,
// little-endian integers, length-prefixed strings and records.

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace drift::record::mcap {

inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

template <typename T>
inline void put(std::string& out, T v) {
  // Little-endian on the wire; every target of drift-rt is little-endian (x86-64, aarch64).
  static_assert(std::endian::native == std::endian::little);
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}
inline void putStr(std::string& out, std::string_view s) {
  put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out.append(s);
}
// <opcode><u64 content length><content>
inline std::string record(Op op, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  put<uint8_t>(r, op);
  put<uint64_t>(r, content.size());
  r += content;
  return r;
}

template <typename T>
inline T get(std::string_view b, size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

}  // namespace drift::record::mcap
