#pragma once
// The word seqlock of the latest-value boards (comms/dds LatestBoard, the observation and
// feature boards; layouts in docs/vision_boards.md): the payload lives as naturally aligned
// 8-byte atomic words. The writer makes the generation odd, stores every payload word with
// release and stores the next even generation with release; the reader acquire-loads the
// generation, acquire-loads every word and re-checks the generation. A reader that sees any
// word of a newer write also sees the odd generation stored before it, so its re-check fails:
// no fences, never a data race in the C++ memory model (ThreadSanitizer agrees), and on x86-64
// the loads and stores are plain moves.
//
// These helpers only copy; the generation word and where it lives stay with each structure, so
// no shm byte layout depends on this header. (rt::StateBoard keeps its own fenced seqlock: its
// fields are typed atomics of several widths, not a word array.)

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace drift::base {

// Number of 8-byte words that hold `bytes` (the last one zero-padded).
constexpr size_t seqlockWords(size_t bytes) noexcept {
  return (bytes + 7) / 8;
}

// Writer side. RT-safe. `dst` holds seqlockWords(bytes) words.
inline void storeWords(std::atomic<uint64_t>* dst, const void* src, size_t bytes) noexcept {
  const auto* s = static_cast<const unsigned char*>(src);
  const size_t full = bytes / 8;
  for (size_t i = 0; i < full; ++i) {
    uint64_t w;
    std::memcpy(&w, s + 8 * i, 8);
    // release: a reader whose acquire load sees this word also sees the odd generation.
    dst[i].store(w, std::memory_order_release);
  }
  if (const size_t tail = bytes % 8; tail != 0) {
    uint64_t w = 0;
    std::memcpy(&w, s + 8 * full, tail);
    // release: as above (the padding bytes of the last word are zero).
    dst[full].store(w, std::memory_order_release);
  }
}

// Reader side. RT-safe.
inline void loadWords(void* dst, const std::atomic<uint64_t>* src, size_t bytes) noexcept {
  auto* d = static_cast<unsigned char*>(dst);
  const size_t full = bytes / 8;
  for (size_t i = 0; i < full; ++i) {
    // acquire: pairs with the writer's release store of the word (see storeWords).
    const uint64_t w = src[i].load(std::memory_order_acquire);
    std::memcpy(d + 8 * i, &w, 8);
  }
  if (const size_t tail = bytes % 8; tail != 0) {
    // acquire: as above.
    const uint64_t w = src[full].load(std::memory_order_acquire);
    std::memcpy(d + 8 * full, &w, tail);
  }
}

// Generation the writer stores before filling a buffer: the next odd value (a writer killed
// mid-write leaves an odd value; the next one skips past it).
constexpr uint64_t nextOdd(uint64_t g) noexcept {
  return (g & 1U) != 0 ? g + 2 : g + 1;
}

}  // namespace drift::base
