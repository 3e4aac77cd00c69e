#pragma once
// LatestBoard<T>: a latest-value board (seqlock) that hands the newest value of a trivially
// copyable T from one writer thread to one or more reader threads.
//
// Thread contract: writeFromNonRT() by one writer thread only (the DDS receive thread);
// readFromRT() by any number of readers (the RT executor). The writer never waits for readers;
// readers never block the writer and give up after a bounded number of attempts (a torn read
// is never returned). The payload is stored as atomic words (the word seqlock of
// base/seqlock.hpp), so concurrent access is race-free in the C++ memory model (and under TSan).

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "base/cache_line.hpp"
#include "base/seqlock.hpp"

namespace drift::comms::dds {

template <typename T>
class LatestBoard {
  static_assert(std::is_trivially_copyable_v<T>, "LatestBoard copies T as raw words");

 public:
  static constexpr int kReadAttempts = 8;

  LatestBoard() = default;
  LatestBoard(const LatestBoard&) = delete;
  LatestBoard& operator=(const LatestBoard&) = delete;

  // Writer thread only. Bounded: one copy of T, no waiting.
  void writeFromNonRT(const T& value) noexcept {
    const uint64_t s = seq_.load(std::memory_order_relaxed);  // own counter: no sync needed
    seq_.store(s + 1, std::memory_order_relaxed);             // odd: write in progress
    // Release word stores: a reader that sees a new word also sees the odd count stored
    // before it, so its re-check of seq_ fails (no fence needed; TSan-friendly).
    base::storeWords(words_.data(), &value, sizeof(T));
    // release: publishes the payload words to the reader's acquire load of seq_.
    seq_.store(s + 2, std::memory_order_release);
  }

  // RT-safe. Copies the newest value into `out` and its version (number of writes so far) into
  // `version`. Returns false when nothing was written yet or every attempt raced with a write.
  bool readFromRT(T& out, uint64_t& version) const noexcept {
    std::array<uint64_t, kWords> tmp;
    for (int attempt = 0; attempt < kReadAttempts; ++attempt) {
      // acquire: pairs with the writer's final release store; payload of that write visible.
      const uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 == 0) return false;
      if (s1 & 1U) continue;  // write in progress
      // Acquire word loads: pair with the writer's release stores (see writeFromNonRT).
      base::loadWords(tmp.data(), words_.data(), sizeof(T));
      // relaxed: ordered after the payload loads by their acquire semantics.
      const uint64_t s2 = seq_.load(std::memory_order_relaxed);
      if (s1 == s2) {
        std::memcpy(static_cast<void*>(&out), tmp.data(), sizeof(T));
        version = s1 / 2;
        return true;
      }
    }
    return false;
  }

  // Number of completed writes (any thread; a statistic).
  uint64_t version() const noexcept {
    return seq_.load(std::memory_order_acquire) / 2;  // acquire: pairs with the writer's release
  }

 private:
  static constexpr size_t kWords = base::seqlockWords(sizeof(T));
  alignas(base::kCacheLine) std::atomic<uint64_t> seq_{0};  // even = stable, odd = in progress
  alignas(base::kCacheLine) std::array<std::atomic<uint64_t>, kWords> words_{};
};

}  // namespace drift::comms::dds
