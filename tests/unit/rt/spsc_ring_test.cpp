#include "rt/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <array>
#include <thread>

namespace drift::rt {
namespace {

TEST(SpscRing, CapacityRoundsUpToPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(1).capacity(), 2U);
  EXPECT_EQ(SpscRing<int>(5).capacity(), 8U);
  EXPECT_EQ(SpscRing<int>(8).capacity(), 8U);
}

TEST(SpscRing, FifoOrderAndFullEmpty) {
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

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<uint64_t> r(2);
  uint64_t v = 0;
  for (uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(r.tryPush(i));
    ASSERT_TRUE(r.tryPop(v));
    ASSERT_EQ(v, i);
  }
}

struct Payload {
  uint64_t seq;
  std::array<uint64_t, 31> body;  // every word = seq: a torn copy is detectable
};

TEST(SpscRingStress, TwoThreadsNoLossNoTearNoReorder) {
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
}  // namespace drift::rt
