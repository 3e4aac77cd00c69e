// C++ head vs the PyTorch reference (goldens generated during the build), the exact prefix
// copy, request rejection and the feature K/V cache.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "golden_case.hpp"
#include "policy/head/drifov_head.hpp"
#include "policy/head/isa.hpp"
#include "tests/support/float_compare.hpp"

namespace drift::policy {
namespace {

using test::GoldenCase;
using test::loadGoldenCase;

// PyTorch (goldens made at build time, any CPU) vs our kernels on any path: float32 rounding
// differs per dot product (longest: ffn_dim = 256 of make_goldens.py's SMALL head) and grows
// over 2 blocks; 2e-5 of the output scale (~170 eps) is 10x what the baseline and AVX paths
// show, and 100x below a one-row bias or mask error.
constexpr drift::test::ScaledTolerance kTolerance{2e-5f, 256};
// VDPBF16PS path (avx512_bf16): every product rounds its activation operands to bf16, whose
// unit roundoff is u = 2^-9 (8 significant bits). One rounded operand of a
// product y = sum_k w_k x_k (1 + d_k), |d_k| <= u, with d_k independent and about uniform,
// errs by sqrt(sum w_k^2 x_k^2) u / sqrt(3) ~ |y| u / sqrt(3) for the goldens' random weights
// (N(0, 1/in)) and LayerNorm-scaled inputs, independent of the dot length; the FP32
// accumulation adds ~k * 2^-24, negligible. Roundings along the longest chain: the state
// encoder 2, per block the six weight products (Q/K/V, output, cross Q, output, FFN up, down)
// plus the two attention products of self- and of cross-attention, which round both
// operands (Q and K for the scores, the softmax probabilities and V for the context: 8), so
// 14 per block x 2 blocks, decoder 2: 32. Their errors add in quadrature: sqrt(32) u /
// sqrt(3) = 6.4e-3 relative standard error, and the largest of the 120 outputs of a case lies
// within ~3 standard errors: rtol = 1.9e-2 of the output scale (observed: 0.56-0.98 %;
// 0.65-0.86 % before the attention products were bf16). Smaller errors of the bf16 kernel
// itself are caught by packed_gemm_test.cpp (exact to FP32 rounding on bf16-rounded inputs)
// and the FP32 paths of the same cases at kTolerance.
constexpr float kBf16Unit = 1.0f / 512.0f;
constexpr float kSqrtBf16Roundings = 5.656854f;  // sqrt(32)
constexpr drift::test::ScaledTolerance kBf16DotTolerance{
    3.0f * kSqrtBf16Roundings * kBf16Unit / 1.7320508f, 256};

GoldenCase mustLoadCase(const std::string& name) {
  auto c = loadGoldenCase(name);
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error());
  return c.ok() ? std::move(c.value()) : GoldenCase{};
}

DrifOvHead mustLoadHead(const GoldenCase& c, int threads, WeightType dtype = WeightType::kF32) {
  auto opts = test::goldenLoadOptions(c.model_path, c.embodiment, threads);
  opts.dtype = dtype;
  auto h = DrifOvHead::load(opts);
  if (!h.ok()) {
    ADD_FAILURE() << h.error();
    std::abort();
  }
  return std::move(h.value());
}

float maxAbsErr(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0.0f;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

// CTest runs this binary once per kernel path (isa_<path>.*, DRIFT_ISA set): the path must
// be the one asked for, or the parity cases below would test another path twice.
TEST(IsaPath, DriftIsaSelectsTheKernelPath) {
  const char* env = std::getenv("DRIFT_ISA");
  if (env == nullptr) GTEST_SKIP() << "DRIFT_ISA unset; the detected path is " << describeIsa();
  const IsaChoice& c = isaChoice();
  ASSERT_TRUE(c.forced) << describeIsa();
  if (!c.note.empty()) GTEST_SKIP() << describeIsa();  // this CPU lacks the asked-for ISA
  EXPECT_STREQ(isaName(c.isa), env);
  EXPECT_EQ(packedGemmEnabled(), c.isa != Isa::kBaseline);
}

class HeadParity : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(HeadParity, MatchesReference) {
  const auto& [name, threads] = GetParam();
  const GoldenCase c = mustLoadCase(name);
  DrifOvHead head = mustLoadHead(c, threads);
  ASSERT_EQ(c.expected.size(),
            static_cast<std::size_t>(head.dims().horizon * head.dims().action_dim));
  std::vector<float> out(c.expected.size(), std::nanf(""));
  ASSERT_EQ(head.predict(c.request(1), out), HeadStatus::kOk);
  const drift::test::Closeness cl = drift::test::closeness(out, c.expected, kTolerance);
  std::printf("[ parity   ] %-20s t%d max |C++ - PyTorch| = %.3g, max|ref| = %.3g, bound %.3g\n",
              name.c_str(), threads, static_cast<double>(cl.max_err), static_cast<double>(cl.scale),
              static_cast<double>(cl.bound));
  EXPECT_TRUE(drift::test::allCloseScaled(out, c.expected, kTolerance))
      << name << " with " << threads << " threads";
  // A second call reuses the cached memory K/V and must give the same chunk bit for bit.
  std::vector<float> again(out.size());
  ASSERT_EQ(head.predict(c.request(1), again), HeadStatus::kOk);
  EXPECT_EQ(std::memcmp(out.data(), again.data(), out.size() * sizeof(float)), 0);
}

INSTANTIATE_TEST_SUITE_P(
    Goldens, HeadParity,
    ::testing::Combine(::testing::Values("no_prefix", "partial_prefix", "full_prefix",
                                         "offset_zero", "uncond", "uncond_prefix", "bf16_no_prefix",
                                         "bf16_partial_prefix"),
                       ::testing::Values(1, 2)),
    [](const ::testing::TestParamInfo<HeadParity::ParamType>& p) {
      return std::get<0>(p.param) + "_t" + std::to_string(std::get<1>(p.param));
    });

// A head loaded with dtype bf16, against the reference run on the same bf16-rounded weights
// in float32 (the bf16 files hold exactly those weights; f32_file_as_bf16 is rounded at
// load, and the generator rounded its reference the same way).
class HeadParityBf16 : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(HeadParityBf16, MatchesReferenceOnRoundedWeights) {
  const auto& [name, threads] = GetParam();
  const GoldenCase c = mustLoadCase(name);
  DrifOvHead head = mustLoadHead(c, threads, WeightType::kBf16);
  EXPECT_EQ(head.dims().dtype, WeightType::kBf16);
  // The path is the CPU's and DRIFT_ISA's choice: VDPBF16PS on avx512_bf16 only.
  EXPECT_EQ(head.dims().bf16_dot, activeIsa() == Isa::kAvx512Bf16) << describeIsa();
  std::vector<float> out(c.expected.size(), std::nanf(""));
  ASSERT_EQ(head.predict(c.request(1), out), HeadStatus::kOk);
  const drift::test::ScaledTolerance tol = head.dims().bf16_dot ? kBf16DotTolerance : kTolerance;
  const drift::test::Closeness cl = drift::test::closeness(out, c.expected, tol);
  std::printf("[ parity   ] %-20s t%d %s max |C++ - PyTorch| = %.3g, max|ref| = %.3g, bound %.3g\n",
              name.c_str(), threads, head.dims().bf16_dot ? "vdpbf16ps" : "fp32     ",
              static_cast<double>(cl.max_err), static_cast<double>(cl.scale),
              static_cast<double>(cl.bound));
  EXPECT_TRUE(drift::test::allCloseScaled(out, c.expected, tol)) << name << " t" << threads;
  std::vector<float> again(out.size());
  ASSERT_EQ(head.predict(c.request(1), again), HeadStatus::kOk);
  EXPECT_EQ(std::memcmp(out.data(), again.data(), out.size() * sizeof(float)), 0);
}

INSTANTIATE_TEST_SUITE_P(Goldens, HeadParityBf16,
                         ::testing::Combine(::testing::Values("bf16_no_prefix",
                                                              "bf16_partial_prefix",
                                                              "f32_file_as_bf16"),
                                            ::testing::Values(1, 2)),
                         [](const ::testing::TestParamInfo<HeadParityBf16::ParamType>& p) {
                           return std::get<0>(p.param) + "_t" +
                                  std::to_string(std::get<1>(p.param));
                         });

TEST(HeadParityBf16, F32FileLoadedAsBf16DiffersFromF32) {
  // The rounding at load must really happen: the F32 head's own chunk is farther from the
  // rounded reference than the bf16 head's (bf16 rounding of every weight moves outputs by
  // ~1e-3 of their scale, far above kTolerance).
  const GoldenCase c = mustLoadCase("f32_file_as_bf16");
  DrifOvHead f32 = mustLoadHead(c, 1, WeightType::kF32);
  DrifOvHead bf16 = mustLoadHead(c, 1, WeightType::kBf16);
  std::vector<float> a(c.expected.size()), b(c.expected.size());
  ASSERT_EQ(f32.predict(c.request(1), a), HeadStatus::kOk);
  ASSERT_EQ(bf16.predict(c.request(1), b), HeadStatus::kOk);
  EXPECT_FALSE(drift::test::allCloseScaled(a, c.expected, kTolerance));
  if (bf16.dims().bf16_dot) {
    // VDPBF16PS rounds the activations too, which moves the outputs by as much as the weight
    // rounding does (both ~1 % of the scale here): which of the two heads lands closer to the
    // reference is then decided by where individual roundings fall, not by the load. The
    // bf16 storage is the rounding here; the parity tests above bound its error.
    EXPECT_LT(bf16.dims().weight_bytes, f32.dims().weight_bytes * 6 / 10);  // half, + biases
  } else {
    // FP32 kernels on the rounded weights: the bf16 head reproduces the rounded reference.
    EXPECT_LT(maxAbsErr(b, c.expected), maxAbsErr(a, c.expected));
    EXPECT_EQ(bf16.dims().weight_bytes, f32.dims().weight_bytes);  // rounded, stored FP32
  }
}

TEST(HeadParity, EveryGeneratedCaseIsCovered) {
  // The generator's case list and the instantiations above must not drift apart.
  const auto names = test::goldenCaseNames();
  EXPECT_EQ(names.size(), 9u);
}

TEST(HeadPrefix, CommittedCoordinatesAreBitIdentical) {
  for (const char* name :
       {"partial_prefix", "full_prefix", "offset_zero", "uncond_prefix", "bf16_partial_prefix"}) {
    GoldenCase c = mustLoadCase(name);
    DrifOvHead head = mustLoadHead(c, 1);
    const auto ad = static_cast<std::size_t>(head.dims().action_dim);
    // Values that a normalize/unnormalize round trip would not reproduce exactly.
    for (std::size_t k = 0; k < c.prefix.size(); ++k)
      c.prefix[k] = c.prefix[k] * 1.0000001f + 1e-7f;
    std::vector<float> out(c.expected.size());
    ASSERT_EQ(head.predict(c.request(7), out), HeadStatus::kOk);
    std::size_t committed = 0, free_coords = 0;
    for (std::size_t h = 0; h < static_cast<std::size_t>(c.prefix_len); ++h) {
      for (std::size_t j = 0; j < ad; ++j) {
        const std::size_t k = h * ad + j;
        if (c.prefix_mask[k]) {
          ++committed;
          EXPECT_EQ(std::bit_cast<std::uint32_t>(out[k]), std::bit_cast<std::uint32_t>(c.prefix[k]))
              << name << " row " << h << " coord " << j;
        } else {
          ++free_coords;
        }
      }
    }
    EXPECT_GT(committed, 0u) << name;
    if (std::string(name) != "full_prefix") {
      EXPECT_GT(free_coords, 0u) << name;
    }
  }
}

TEST(HeadPrefix, PrefixConditionsTheSuffix) {
  // With conditioning, changing a committed row must change the generated suffix (the
  // prefix acts through self-attention); without it, the suffix must not change.
  for (const char* name : {"partial_prefix", "uncond_prefix"}) {
    GoldenCase c = mustLoadCase(name);
    DrifOvHead head = mustLoadHead(c, 1);
    std::vector<float> a(c.expected.size()), b(c.expected.size());
    ASSERT_EQ(head.predict(c.request(1), a), HeadStatus::kOk);
    for (float& p : c.prefix)
      p += 0.3f;
    ASSERT_EQ(head.predict(c.request(1), b), HeadStatus::kOk);
    const std::size_t suffix = static_cast<std::size_t>(c.prefix_len * head.dims().action_dim);
    const std::vector<float> sa(a.begin() + static_cast<long>(suffix), a.end());
    const std::vector<float> sb(b.begin() + static_cast<long>(suffix), b.end());
    if (head.dims().prefix_conditioning) {
      EXPECT_GT(maxAbsErr(sa, sb), 1e-3f) << name;
    } else {
      EXPECT_EQ(maxAbsErr(sa, sb), 0.0f) << name;
    }
  }
}

TEST(HeadRequestChecks, RejectsOffsetBeyondPrefixAndBadShapes) {
  GoldenCase c = mustLoadCase("partial_prefix");
  DrifOvHead head = mustLoadHead(c, 1);
  std::vector<float> out(c.expected.size(), 42.0f);
  HeadRequest r = c.request(1);
  r.offset = r.prefix_len + 1;
  EXPECT_EQ(head.predict(r, out), HeadStatus::kOffsetExceedsPrefix);
  EXPECT_NE(std::string(headStatusMessage(HeadStatus::kOffsetExceedsPrefix)).find("offset"),
            std::string::npos);
  EXPECT_TRUE(std::all_of(out.begin(), out.end(), [](float v) { return v == 42.0f; }))
      << "a rejected request must not write the output";
  r = c.request(1);
  r.offset = -1;
  EXPECT_EQ(head.predict(r, out), HeadStatus::kNegativeOffset);
  r = c.request(1);
  r.prefix_len = head.dims().horizon;  // no suffix left to generate
  EXPECT_EQ(head.predict(r, out), HeadStatus::kBadPrefixLength);
  r = c.request(1);
  r.prefix = r.prefix.first(r.prefix.size() - 1);
  EXPECT_EQ(head.predict(r, out), HeadStatus::kBadPrefixShape);
  r = c.request(1);
  r.state = r.state.first(r.state.size() - 1);
  EXPECT_EQ(head.predict(r, out), HeadStatus::kBadStateShape);
  r = c.request(1);
  r.is_image = r.is_image.first(1);
  EXPECT_EQ(head.predict(r, out), HeadStatus::kBadTokenShape);
  r = c.request(1);
  EXPECT_EQ(head.predict(r, std::span<float>(out).first(out.size() - 1)),
            HeadStatus::kBadOutputShape);
  std::vector<float> state = c.state;
  state[0] = std::nanf("");
  r = c.request(1);
  r.state = state;
  EXPECT_EQ(head.predict(r, out), HeadStatus::kNonFiniteInput);
  EXPECT_TRUE(std::all_of(out.begin(), out.end(), [](float v) { return v == 42.0f; }));
}

TEST(HeadRequestChecks, NonFiniteTokenIsRefusedPaddingIncluded) {
  GoldenCase c = mustLoadCase("partial_prefix");
  DrifOvHead head = mustLoadHead(c, 1);
  std::vector<float> out(c.expected.size(), 42.0f);
  const auto dim = static_cast<size_t>(head.dims().vl_dim);
  HeadRequest r = c.request(1);
  std::vector<float> tokens(r.vl_tokens.begin(), r.vl_tokens.end());
  std::vector<uint8_t> valid(r.token_valid.begin(), r.token_valid.end());
  ASSERT_GE(valid.size(), 2U);
  for (const uint8_t v : {uint8_t{1}, uint8_t{0}}) {  // a valid token, then a padding one
    for (const float bad : {std::nanf(""), INFINITY}) {
      tokens[dim + 3] = bad;  // token 1
      valid[1] = v;
      r.vl_tokens = tokens;
      r.token_valid = valid;
      EXPECT_EQ(head.predict(r, out), HeadStatus::kNonFiniteTokens);
      EXPECT_TRUE(std::all_of(out.begin(), out.end(), [](float x) { return x == 42.0f; }))
          << "a refused request must not write the output";
    }
  }
  EXPECT_NE(std::string(headStatusMessage(HeadStatus::kNonFiniteTokens)).find("VL token"),
            std::string::npos);
}

TEST(HeadFeatureCache, ReusedWhileSeqUnchangedAndRecomputedWhenItChanges) {
  const GoldenCase a = mustLoadCase("no_prefix");
  const GoldenCase b = mustLoadCase("offset_zero");  // same weights, other features
  DrifOvHead head = mustLoadHead(a, 2);
  std::vector<float> out_a(a.expected.size()), out(a.expected.size());
  ASSERT_EQ(head.predict(a.request(10), out_a), HeadStatus::kOk);
  EXPECT_TRUE(drift::test::allCloseScaled(out_a, a.expected, kTolerance));

  // Same seq, other features: the cache is (by contract) reused, so features are not read.
  HeadRequest stale = a.request(10);
  stale.vl_tokens = b.vl;
  ASSERT_EQ(head.predict(stale, out), HeadStatus::kOk);
  EXPECT_EQ(std::memcmp(out.data(), out_a.data(), out.size() * sizeof(float)), 0);

  // New seq: recomputed from b's features.
  ASSERT_EQ(head.predict(b.request(11), out), HeadStatus::kOk);
  EXPECT_TRUE(drift::test::allCloseScaled(out, b.expected, kTolerance));
  // Back to a's features under a new seq, and after an explicit invalidation.
  ASSERT_EQ(head.predict(a.request(12), out), HeadStatus::kOk);
  EXPECT_TRUE(drift::test::allCloseScaled(out, a.expected, kTolerance));
  head.invalidateFeatureCache();
  HeadRequest again = b.request(12);  // seq unchanged, but the cache was invalidated
  ASSERT_EQ(head.predict(again, out), HeadStatus::kOk);
  EXPECT_TRUE(drift::test::allCloseScaled(out, b.expected, kTolerance));
}

TEST(HeadLoad, ReportsDimensionsFromMetadataAndRejectsBadEmbodiment) {
  const GoldenCase c = mustLoadCase("no_prefix");
  DrifOvHead head = mustLoadHead(c, 1);
  EXPECT_EQ(head.dims().n_blocks, 2);
  EXPECT_EQ(head.dims().d_model, 64);
  EXPECT_EQ(head.dims().horizon, 10);
  EXPECT_EQ(head.dims().state_dim, 9);
  EXPECT_EQ(head.dims().action_dim, 12);
  auto bad = DrifOvHead::load(test::goldenLoadOptions(c.model_path, 3, 1));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("embodiment"), std::string::npos) << bad.error();
  auto opts = test::goldenLoadOptions(c.model_path, 1, 1);
  opts.stats_path = "/nonexistent/stats.json";
  auto no_stats = DrifOvHead::load(opts);
  ASSERT_FALSE(no_stats.ok());
  EXPECT_NE(no_stats.error().find("/nonexistent/stats.json"), std::string::npos);
}

}  // namespace
}  // namespace drift::policy
