#pragma once
// SpscRing<T>: the one bounded, lock-free single-producer / single-consumer ring of drift-rt
// (rigtorp/SPSCQueue layout: cache-line separated indices, each side keeps a cached copy of the
// other side's index so the common case touches only its own line). rt::LogRing, the CAN HAL's
// event ring and the DDS HAL's command ring are uses of it.
//
// Thread contract: tryPush() is called by one producer thread only, tryPop() by one consumer
// thread only; capacity()/sizeApprox()/pushedTotal() from any thread. The storage is allocated
// once in the constructor (configure time); push and pop never allocate, lock or make system
// calls. A full ring rejects the push (the caller counts the drop): the producer never waits.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <type_traits>

#include "base/cache_line.hpp"

namespace drift::base {

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing copies values with plain assignment");

 public:
  // Capacity is rounded up to a power of two (at least 2). Allocates (configure time).
  explicit SpscRing(size_t capacity) : mask_(roundUp(capacity) - 1), slots_(new T[mask_ + 1]{}) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t capacity() const noexcept { return mask_ + 1; }

  // RT-safe. Producer thread only. False when the ring is full (nothing is written).
  bool tryPush(const T& value) noexcept {
    const uint64_t head = head_.load(std::memory_order_relaxed);  // own index: no sync needed
    if (head - tail_cache_ > mask_) {
      // acquire: pairs with the consumer's release store of tail_, so the slot it freed is
      // no longer being read when we overwrite it.
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ > mask_) return false;
    }
    slots_[head & mask_] = value;
    // release: publishes the slot contents to the consumer's acquire load of head_.
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // RT-safe. Consumer thread only. False when the ring is empty (`out` is left unchanged).
  bool tryPop(T& out) noexcept {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);  // own index: no sync needed
    if (tail == head_cache_) {
      // acquire: pairs with the producer's release store of head_ (slot contents visible).
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & mask_];
    // release: pairs with the producer's acquire load of tail_; the slot may be reused.
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Approximate fill level, for telemetry from any thread.
  size_t sizeApprox() const noexcept {
    // relaxed: a statistic only; it orders no memory.
    const uint64_t h = head_.load(std::memory_order_relaxed);
    const uint64_t t = tail_.load(std::memory_order_relaxed);  // relaxed: statistic only
    return h >= t ? static_cast<size_t>(h - t) : 0;
  }

  // Number of values ever accepted by tryPush(), for telemetry from any thread.
  uint64_t pushedTotal() const noexcept {
    return head_.load(std::memory_order_relaxed);  // relaxed: a statistic only
  }

 private:
  static size_t roundUp(size_t n) {
    size_t c = 2;
    while (c < n)
      c <<= 1;
    return c;
  }

  const size_t mask_;
  const std::unique_ptr<T[]> slots_;
  // Producer line: its index and its cached view of the consumer's index.
  alignas(kCacheLine) std::atomic<uint64_t> head_{0};  // written by the producer only
  uint64_t tail_cache_ = 0;                            // producer-private
  // Consumer line.
  alignas(kCacheLine) std::atomic<uint64_t> tail_{0};  // written by the consumer only
  uint64_t head_cache_ = 0;                            // consumer-private
  char pad_[kCacheLine - sizeof(std::atomic<uint64_t>) - sizeof(uint64_t)]{};
};

}  // namespace drift::base
