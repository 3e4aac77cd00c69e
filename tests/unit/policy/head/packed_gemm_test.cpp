// The packed GEMM kernels (FP32 and BF16, whole and split ranges) against a double-precision
// product of exactly the operands the kernel multiplies: the bf16-rounded weights, and on
// the VDPBF16PS path the bf16-rounded tokens. What remains is FP32 accumulation error, bound
// rigorously by k * 2^-24 * sum_k |w x| (+ the bias) per output (Higham's gamma_k).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <ostream>
#include <random>
#include <vector>

#include "policy/head/layers.hpp"
#include "policy/head/packed_gemm.hpp"

namespace drift::policy {
namespace {

using Index = Eigen::Index;

TEST(Bf16Rounding, NearestTiesToEven) {
  EXPECT_EQ(toBf16Bits(1.0f), 0x3F80);
  // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties go to the even mantissa (1).
  EXPECT_EQ(toBf16Bits(1.0f + 1.0f / 256.0f), 0x3F80);
  // 1 + 3 * 2^-8 is halfway between 1 + 2^-7 (odd) and 1 + 2^-6: up to the even one.
  EXPECT_EQ(toBf16Bits(1.0f + 3.0f / 256.0f), 0x3F82);
  EXPECT_EQ(toBf16Bits(1.0f + 1.0f / 256.0f + 1.0f / 65536.0f), 0x3F81);  // above half: up
  EXPECT_EQ(toBf16Bits(-2.0f), 0xC000);
  EXPECT_EQ(toBf16Bits(std::numeric_limits<float>::max()), 0x7F80);  // rounds to +inf
  EXPECT_TRUE(std::isnan(fromBf16Bits(toBf16Bits(std::nanf("")))));
  EXPECT_EQ(roundToBf16(3.140625f), 3.140625f);  // representable: unchanged
}

struct Case {
  Index m, k, n;
};
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.m << "x" << c.k << "x" << c.n;
}

class PackedGemm : public ::testing::TestWithParam<std::tuple<Case, WeightType>> {};

TEST_P(PackedGemm, MatchesExactProductOfTheRoundedOperands) {
  // On the baseline path linearBlock() runs Eigen's GEMM on the (rounded) weights: the same
  // bound holds.
  const auto [c, type] = GetParam();
  std::mt19937 rng(11);
  std::normal_distribution<float> nd(0.0f, 1.0f);
  Mat w(c.m, c.k), x(c.k, c.n);
  Vec b(c.m);
  for (Index i = 0; i < w.size(); ++i)
    w.data()[i] = nd(rng);
  for (Index i = 0; i < x.size(); ++i)
    x.data()[i] = nd(rng);
  for (Index i = 0; i < b.size(); ++i)
    b[i] = nd(rng);
  LinearWeights l;
  l.w = w;
  l.b = b;
  l.pack(type);
  const bool dot = type == WeightType::kBf16 && bf16DotEnabled();
  EXPECT_EQ(l.packed.bf16, dot);
  const auto wr = [&](Index r, Index k) {
    return type == WeightType::kBf16 ? roundToBf16(w(r, k)) : w(r, k);
  };
  const auto xr = [&](Index k, Index t) { return dot ? roundToBf16(x(k, t)) : x(k, t); };
  std::vector<float> scratch(static_cast<std::size_t>(packedScratchSize(c.k, c.n)) + 16);
  auto* scr = reinterpret_cast<float*>((reinterpret_cast<std::uintptr_t>(scratch.data()) + 63) &
                                       ~std::uintptr_t{63});

  // Whole product, then the same as two K halves accumulated (split at an even k) over
  // two row ranges, the way the head's workers split a layer.
  Mat whole = Mat::Constant(c.m, c.n, std::nanf(""));
  linearBlock(l, x, whole, Range{0, c.m}, Range{0, c.k}, true, false, Activation::kNone, scr);
  const Index ks = (c.k / 2) & ~Index{1};
  const Index rs = ((c.m / 2) / kPanelRows) * kPanelRows;
  Mat split = Mat::Zero(c.m, c.n);
  for (const Range rows : {Range{0, rs}, Range{rs, c.m}}) {
    linearBlock(l, x, split, rows, Range{0, ks}, false, false, Activation::kNone, scr);
    linearBlock(l, x, split, rows, Range{ks, c.k}, true, true, Activation::kNone, scr);
  }
  double worst = 0.0;
  for (Index t = 0; t < c.n; ++t) {
    for (Index r = 0; r < c.m; ++r) {
      double exact = static_cast<double>(b[r]), mag = std::fabs(exact);
      for (Index k = 0; k < c.k; ++k) {
        const double p = static_cast<double>(wr(r, k)) * static_cast<double>(xr(k, t));
        exact += p;
        mag += std::fabs(p);
      }
      const double bound = static_cast<double>(c.k + 2) * 0x1p-24 * mag;
      const double e1 = std::fabs(static_cast<double>(whole(r, t)) - exact);
      const double e2 = std::fabs(static_cast<double>(split(r, t)) - exact);
      worst = std::max(worst, std::max(e1, e2) / bound);
      ASSERT_LE(e1, bound) << "whole, row " << r << " token " << t;
      ASSERT_LE(e2, bound) << "split, row " << r << " token " << t;
    }
  }
  std::printf("[ gemm     ] %ldx%ldx%ld %s%s: worst error %.3g of the bound\n",
              static_cast<long>(c.m), static_cast<long>(c.k), static_cast<long>(c.n),
              weightTypeName(type), dot ? " (vdpbf16ps)" : "", worst);
}

INSTANTIATE_TEST_SUITE_P(Shapes, PackedGemm,
                         ::testing::Combine(::testing::Values(Case{70, 133, 41}, Case{96, 2100, 15},
                                                              Case{33, 64, 1}),
                                            ::testing::Values(WeightType::kF32, WeightType::kBf16)),
                         [](const auto& p) {
                           const Case c = std::get<0>(p.param);
                           return std::to_string(c.m) + "x" + std::to_string(c.k) + "x" +
                                  std::to_string(c.n) + "_" + weightTypeName(std::get<1>(p.param));
                         });

}  // namespace
}  // namespace drift::policy
