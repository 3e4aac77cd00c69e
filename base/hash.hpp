#pragma once
// FNV-1a over 64-bit words and alignment arithmetic, used to compute (and check) the layout
// hashes and offsets of the shm segments. The byte order of the hash is part of those layouts
// (docs/queue.md, docs/vision_boards.md): each word is hashed least significant byte first.

#include <cstdint>

namespace drift::base {

inline constexpr uint64_t kFnvBasis = 0xcbf29ce484222325ULL;
inline constexpr uint64_t kFnvPrime = 0x100000001b3ULL;

// Folds the eight bytes of `v` (little-endian order) into the running hash `h`.
constexpr uint64_t fnv1a(uint64_t h, uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) {
    h ^= (v >> (8 * i)) & 0xFFU;
    h *= kFnvPrime;
  }
  return h;
}

// Smallest multiple of `a` (> 0) that is >= v.
constexpr uint64_t alignUp(uint64_t v, uint64_t a) noexcept {
  return (v + a - 1) / a * a;
}

}  // namespace drift::base
