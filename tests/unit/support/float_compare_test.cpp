// The scaled golden comparison (float_compare.hpp): float32 reordering noise passes, an error
// a real bug would make fails.
#include "tests/support/float_compare.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace drift::test {
namespace {

constexpr std::size_t kN = 256;  // dot-product length, as in the head's FFN
constexpr ScaledTolerance kTol{2e-5f, kN};

struct Dots {
  std::vector<float> forward, backward, exact;
};

// 64 dot products of O(1) vectors, summed in float32 in two orders and exactly in double.
Dots dots() {
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Dots d;
  for (int r = 0; r < 64; ++r) {
    std::vector<float> a(kN), b(kN);
    for (std::size_t i = 0; i < kN; ++i) {
      a[i] = n(rng);
      b[i] = n(rng) / 16.0f;  // outputs of O(1), like a layer with 1/sqrt(fan-in) weights
    }
    float f = 0.0f, g = 0.0f;
    double e = 0.0;
    for (std::size_t i = 0; i < kN; ++i) {
      f = std::fma(a[i], b[i], f);
      g += a[kN - 1 - i] * b[kN - 1 - i];
      e += static_cast<double>(a[i]) * static_cast<double>(b[i]);
    }
    d.forward.push_back(f);
    d.backward.push_back(g);
    d.exact.push_back(static_cast<float>(e));
  }
  return d;
}

TEST(FloatCompare, SummationOrderAndFmaNoisePasses) {
  const Dots d = dots();
  EXPECT_TRUE(allCloseScaled(d.forward, d.backward, kTol));
  EXPECT_TRUE(allCloseScaled(d.forward, d.exact, kTol));
  // The noise is real (the orders differ) yet far inside the bound.
  const Closeness c = closeness(d.forward, d.backward, kTol);
  EXPECT_GT(c.max_err, 0.0f);
  EXPECT_LT(c.max_err, c.bound / 4.0f);
}

TEST(FloatCompare, AnErrorOfATenThousandthOfTheScaleFails) {
  const Dots d = dots();
  const float scale = closeness(d.exact, d.exact, kTol).scale;
  std::vector<float> bad = d.forward;
  bad[17] += 1e-4f * scale;
  EXPECT_FALSE(allCloseScaled(bad, d.exact, kTol));
}

TEST(FloatCompare, NonFiniteOrMissingValuesFail) {
  const Dots d = dots();
  std::vector<float> bad = d.forward;
  bad[3] = std::nanf("");
  EXPECT_FALSE(allCloseScaled(bad, d.exact, kTol));
  bad = d.forward;
  bad.pop_back();
  EXPECT_FALSE(allCloseScaled(bad, d.exact, kTol));
}

TEST(FloatCompare, BoundScalesWithTheValues) {
  const std::vector<float> small{1e-3f, -2e-3f}, large{1e3f, -2e3f};
  EXPECT_FLOAT_EQ(closeness(small, small, kTol).bound, 2e-5f * 2e-3f + kF32Eps * kN);
  EXPECT_FLOAT_EQ(closeness(large, large, kTol).bound, 2e-5f * 2e3f + kF32Eps * kN);
}

}  // namespace
}  // namespace drift::test
