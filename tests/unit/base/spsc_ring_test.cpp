// base::SpscRing: capacity, FIFO order, full/empty, wrap-around, and a two-thread stress test
// (also run under ThreadSanitizer, scripts/test.sh).
#include "base/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <array>
#include <thread>

namespace drift::base {
namespace {

TEST(BaseSpscRing, CapacityRoundsUpToPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(1).capacity(), 2U);
  EXPECT_EQ(SpscRing<int>(5).capacity(), 8U);
  EXPECT_EQ(SpscRing<int>(8).capacity(), 8U);
  EXPECT_EQ(SpscRing<int>(0).capacity(), 2U);
  EXPECT_EQ(SpscRing<int>(1025).capacity(), 2048U);
}

TEST(BaseSpscRing, HoldsExactlyItsCapacityAndCountsPushes) {
  SpscRing<uint32_t> r(1024);
  for (uint32_t i = 0; i < 1024; ++i)
    ASSERT_TRUE(r.tryPush(i)) << i;
  EXPECT_FALSE(r.tryPush(7));
  EXPECT_EQ(r.pushedTotal(), 1024U) << "a rejected push is not counted";
  uint32_t v = 0;
  ASSERT_TRUE(r.tryPop(v));
  EXPECT_EQ(v, 0U);
  EXPECT_TRUE(r.tryPush(1024)) << "one pop frees exactly one slot";
  EXPECT_FALSE(r.tryPush(1025));
  EXPECT_EQ(r.sizeApprox(), 1024U);
}

TEST(BaseSpscRing, FifoOrderAndFullEmpty) {
  SpscRing<int> r(4);
  int v = -1;
  EXPECT_FALSE(r.tryPop(v));
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(r.tryPush(i));
  EXPECT_FALSE(r.tryPush(99)) << "a full ring must reject, not overwrite";
  EXPECT_EQ(r.sizeApprox(), 4U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.tryPop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(r.tryPop(v));
  EXPECT_EQ(v, 3);
}

TEST(BaseSpscRing, WrapsAroundManyTimes) {
  SpscRing<uint64_t> r(2);
  uint64_t v = 0;
  for (uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(r.tryPush(i));
    ASSERT_TRUE(r.tryPop(v));
    ASSERT_EQ(v, i);
  }
  // Full and empty stay exact across the wrap of the slot index.
  ASSERT_TRUE(r.tryPush(1));
  ASSERT_TRUE(r.tryPush(2));
  EXPECT_FALSE(r.tryPush(3));
  ASSERT_TRUE(r.tryPop(v));
  EXPECT_EQ(v, 1U);
  ASSERT_TRUE(r.tryPop(v));
  EXPECT_EQ(v, 2U);
  EXPECT_FALSE(r.tryPop(v));
  EXPECT_EQ(r.sizeApprox(), 0U);
}

struct Payload {
  uint64_t seq;
  std::array<uint64_t, 31> body;  // every word = seq: a torn copy is detectable
};

TEST(BaseSpscRingStress, TwoThreadsNoLossNoTearNoReorder) {
  SpscRing<Payload> r(8);
  constexpr uint64_t kCount = 200'000;
  uint64_t rejected = 0;
  std::thread producer([&] {
    Payload p{};
    for (uint64_t i = 1; i <= kCount;) {
      p.seq = i;
      p.body.fill(i);
      if (r.tryPush(p)) {
        ++i;
      } else {
        ++rejected;
        std::this_thread::yield();
      }
    }
  });
  uint64_t expect = 1;
  uint64_t torn = 0;
  Payload p{};
  while (expect <= kCount) {
    if (!r.tryPop(p)) {
      std::this_thread::yield();
      continue;
    }
    ASSERT_EQ(p.seq, expect);
    for (uint64_t w : p.body)
      torn += (w != p.seq) ? 1 : 0;
    ++expect;
  }
  producer.join();
  EXPECT_EQ(torn, 0U);
  EXPECT_EQ(expect, kCount + 1);
  EXPECT_FALSE(r.tryPop(p));
}

}  // namespace
}  // namespace drift::base
