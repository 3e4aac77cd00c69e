// The packed GEMM kernels (FP32 and BF16, whole and split ranges) against a double-precision
// product of exactly the operands the kernel multiplies: the bf16-rounded weights, and on
// the VDPBF16PS path the bf16-rounded tokens. What remains is FP32 accumulation error, bound
// rigorously by k * 2^-24 * sum_k |w x| (+ the bias) per output (Higham's gamma_k).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <ostream>
#include <random>
#include <vector>

#include "policy/head/isa.hpp"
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

// The attention products of a bf16 head: operands packed by the caller as bf16 pairs (K^T
// with tokens as rows, V with an odd token count as the depth), against the exact product
// of the bf16-rounded operands; the bound as above.
TEST(PackedGemmBf16, CallerPackedPanelsMatchExactProductOfTheRoundedOperands) {
  if (!bf16DotEnabled()) GTEST_SKIP() << "VDPBF16PS path not active: " << describeIsa();
  std::mt19937 rng(5);
  std::normal_distribution<float> nd(0.0f, 1.0f);
  for (const Case c : {Case{41, 64, 41}, Case{64, 41, 41}, Case{70, 33, 15}}) {
    // A [m, k] stored transposed (row r at a + r * k, as K^T's rows are tokens of a [d, T]
    // matrix); X [k, n] column-major.
    std::vector<float> a(static_cast<std::size_t>(c.m * c.k));
    Mat x(c.k, c.n);
    for (float& v : a)
      v = nd(rng);
    for (Index i = 0; i < x.size(); ++i)
      x.data()[i] = nd(rng);
    const Index k2 = (c.k + 1) / 2, panels = (c.m + kPanelRows - 1) / kPanelRows;
    auto wp = alignedPairZeros(static_cast<std::size_t>(panels * kPanelRows * k2));
    auto xp = alignedFloatZeros(static_cast<std::size_t>(packedScratchSize(c.k, c.n)));
    packPanelsBf16(a.data(), c.k, 1, c.m, c.k, wp.get());
    packTokens(true, x.data(), x.outerStride(), c.k, c.n, xp.get());
    Mat y = Mat::Constant(c.m, c.n, std::nanf(""));
    packedGemmBf16(wp.get(), k2 * kPanelRows, c.m, nullptr,
                   reinterpret_cast<const std::uint32_t*>(xp.get()), k2, c.n, y.data(),
                   y.outerStride(), 0, panels, false);
    for (Index t = 0; t < c.n; ++t) {
      for (Index r = 0; r < c.m; ++r) {
        double exact = 0.0, mag = 0.0;
        for (Index k = 0; k < c.k; ++k) {
          const double p =
              static_cast<double>(roundToBf16(a[static_cast<std::size_t>(r * c.k + k)])) *
              static_cast<double>(roundToBf16(x(k, t)));
          exact += p;
          mag += std::fabs(p);
        }
        ASSERT_LE(std::fabs(static_cast<double>(y(r, t)) - exact),
                  static_cast<double>(c.k + 2) * 0x1p-24 * mag)
            << c.m << "x" << c.k << "x" << c.n << ", row " << r << " token " << t;
      }
    }
  }
}

// packPanels() and packPanelsBf16() in both layouts attention uses (rows strided with
// contiguous k: K^T; contiguous rows with k strided: V), with a partial last panel and an odd
// k, element by element against their definition: packing only moves and rounds, so exact.
TEST(PackPanels, BothLayoutsMatchTheDefinitionExactly) {
  std::mt19937 rng(9);
  std::normal_distribution<float> nd(0.0f, 1.0f);
  for (const Index rows : {Index{1}, Index{17}, Index{41}, Index{64}}) {
    for (const Index k : {Index{1}, Index{16}, Index{33}, Index{64}}) {
      for (const bool row_major : {true, false}) {
        // A(r, kk) = a[r * rs + kk * cs], with a leading dimension larger than needed.
        const Index ld = (row_major ? k : rows) + 3;
        const Index rs = row_major ? ld : 1, cs = row_major ? 1 : ld;
        std::vector<float> a(static_cast<std::size_t>(ld * (row_major ? rows : k)));
        for (float& v : a)
          v = nd(rng);
        const auto at = [&](Index r, Index kk) {
          return a[static_cast<std::size_t>(r * rs + kk * cs)];
        };
        const Index panels = (rows + kPanelRows - 1) / kPanelRows, k2 = (k + 1) / 2;
        std::vector<float> f(static_cast<std::size_t>(panels * kPanelRows * k), -1.0f);
        packPanels(a.data(), rs, cs, rows, k, f.data());
        for (Index p = 0; p < panels; ++p) {
          for (Index kk = 0; kk < k; ++kk) {
            for (Index r = 0; r < kPanelRows; ++r) {
              const Index row = p * kPanelRows + r;
              ASSERT_EQ(f[static_cast<std::size_t>((p * k + kk) * kPanelRows + r)],
                        row < rows ? at(row, kk) : 0.0f)
                  << rows << "x" << k << (row_major ? " rows" : " cols") << " p" << p << " k" << kk
                  << " r" << r;
            }
          }
        }
        if (!bf16DotEnabled()) continue;  // pairs feed only the VDPBF16PS kernel
        std::vector<std::uint32_t> b(static_cast<std::size_t>(panels * kPanelRows * k2), ~0u);
        packPanelsBf16(a.data(), rs, cs, rows, k, b.data());
        for (Index p = 0; p < panels; ++p) {
          for (Index j = 0; j < k2; ++j) {
            for (Index r = 0; r < kPanelRows; ++r) {
              const Index row = p * kPanelRows + r;
              const std::uint32_t lo = row < rows ? toBf16Bits(at(row, 2 * j)) : 0u;
              const std::uint32_t hi =
                  row < rows && 2 * j + 1 < k ? toBf16Bits(at(row, 2 * j + 1)) : 0u;
              ASSERT_EQ(b[static_cast<std::size_t>((p * k2 + j) * kPanelRows + r)], lo | (hi << 16))
                  << rows << "x" << k << (row_major ? " rows" : " cols") << " bf16 p" << p << " j"
                  << j << " r" << r;
            }
          }
        }
      }
    }
  }
}

// tanh-GELU on every path (AVX-512 code on avx512*, Eigen elsewhere) against double
// precision: both evaluate exp or tanh to a few ulp, and the argument u = c (a + 0.044715
// a^3) to ~2 ulp, which moves exp(-2u) by ~|2u| 2^-23 relative; 2^-20 max(1, |a|) covers
// both for |a| <= 8 with margin and is 1000x below a wrong constant.
TEST(Activations, GeluTanhMatchesDoublePrecision) {
  Mat y(37, 3);
  for (Index i = 0; i < y.size(); ++i)
    y.data()[i] = -8.0f + 16.0f * static_cast<float>(i) / static_cast<float>(y.size() - 1);
  const Mat a = y;
  applyActivation(y, Activation::kGeluTanh);
  for (Index i = 0; i < y.size(); ++i) {
    const double v = a.data()[i];
    const double ref = 0.5 * v * (1.0 + std::tanh(0.7978845608028654 * (v + 0.044715 * v * v * v)));
    EXPECT_NEAR(y.data()[i], ref, 0x1p-20 * std::max(1.0, std::fabs(v))) << "a = " << v;
  }
}

// Attention's softmax (through a one-head attention with identity V, so that the context is
// the probabilities) against double precision: exp to a few ulp and one division per column
// keep each probability (<= 1) within 2^-21 absolute.
TEST(Activations, AttentionSoftmaxMatchesDoublePrecision) {
  const Index hd = 32, tk = 19, tq = 3;
  std::mt19937 rng(3);
  std::normal_distribution<float> nd(0.0f, 3.0f);
  Mat q(hd, tq), k(hd, tk), v = Mat::Zero(hd, tk), ctx(hd, tq), scores(tk, tq);
  for (Index i = 0; i < q.size(); ++i)
    q.data()[i] = nd(rng);
  for (Index i = 0; i < k.size(); ++i)
    k.data()[i] = nd(rng);
  for (Index j = 0; j < tk; ++j)
    v(j, j) = 1.0f;
  attentionHeadRange(q, k, v, 1, ctx, scores, Range{0, 1});
  for (Index t = 0; t < tq; ++t) {
    std::vector<double> s(static_cast<std::size_t>(tk));
    double mx = -1e300, sum = 0.0;
    for (Index j = 0; j < tk; ++j) {
      double d = 0.0;
      for (Index i = 0; i < hd; ++i)
        d += static_cast<double>(k(i, j)) * static_cast<double>(q(i, t));
      s[static_cast<std::size_t>(j)] = d / std::sqrt(static_cast<double>(hd));
      mx = std::max(mx, s[static_cast<std::size_t>(j)]);
    }
    for (double& e : s)
      sum += (e = std::exp(e - mx));
    for (Index j = 0; j < tk; ++j)
      EXPECT_NEAR(ctx(j, t), s[static_cast<std::size_t>(j)] / sum, 0x1p-21)
          << "key " << j << " query " << t;
  }
}

}  // namespace
}  // namespace drift::policy
