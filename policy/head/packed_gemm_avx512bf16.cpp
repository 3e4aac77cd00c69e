// AVX512_BF16 kernel of packedGemm() for BF16 weights: a 32 x 14 tile of FP32 outputs in 28
// zmm accumulators, each VDPBF16PS adding the products of one bf16 pair of k (two k per
// instruction, twice the FP32 kernel's work per instruction, half its weight bytes).
// Compiled for baseline x86-64 like the rest; only the functions below carry
// target("avx512f,avx512bf16"), and they call nothing but intrinsics (always inlined) and
// each other, so no wide instruction can reach a symbol shared with baseline code.
#include <immintrin.h>

#include "policy/head/packed_kernels.hpp"

namespace drift::policy::kernels {

namespace {

using Index = std::ptrdiff_t;

constexpr Index minIndex(Index a, Index b) noexcept {
  return a < b ? a : b;
}

// acc(32 x 14) = W panel rows x packed tokens over pair columns [0, kc2); then y (+)= acc
// (+ bias). Tokens >= nt and rows outside the row masks are not stored.
__attribute__((target("avx512f,avx512bf16"))) void microKernelBf16(
    const std::uint32_t* wp, const std::uint32_t* xp, Index kc2, float* y, Index ldy, int nt,
    __mmask16 m0, __mmask16 m1, const float* bias, bool load_y, Prefetch pf) noexcept {
  __m512 a0[kTileTokens], a1[kTileTokens];
#pragma GCC unroll 14
  for (int t = 0; t < kTileTokens; ++t) {
    a0[t] = _mm512_setzero_ps();
    a1[t] = _mm512_setzero_ps();
  }
  for (Index k = 0; k < kc2; ++k) {
    const auto w0 = reinterpret_cast<__m512bh>(_mm512_load_si512(wp + k * kPanelRows));
    const auto w1 = reinterpret_cast<__m512bh>(_mm512_load_si512(wp + k * kPanelRows + 16));
    const std::uint32_t* xk = xp + k * kTileTokens;
    pf.at(k);
#pragma GCC unroll 14
    for (int t = 0; t < kTileTokens; ++t) {
      const auto xb = reinterpret_cast<__m512bh>(_mm512_set1_epi32(static_cast<int>(xk[t])));
      a0[t] = _mm512_dpbf16_ps(a0[t], xb, w0);
      a1[t] = _mm512_dpbf16_ps(a1[t], xb, w1);
    }
  }
  const __m512 b0 = bias ? _mm512_maskz_loadu_ps(m0, bias) : _mm512_setzero_ps();
  const __m512 b1 = bias ? _mm512_maskz_loadu_ps(m1, bias + 16) : _mm512_setzero_ps();
  for (int t = 0; t < nt; ++t) {
    float* yt = y + t * ldy;
    __m512 v0 = _mm512_add_ps(a0[t], b0);
    __m512 v1 = _mm512_add_ps(a1[t], b1);
    if (load_y) {
      v0 = _mm512_add_ps(v0, _mm512_maskz_loadu_ps(m0, yt));
      v1 = _mm512_add_ps(v1, _mm512_maskz_loadu_ps(m1, yt + 16));
    }
    _mm512_mask_storeu_ps(yt, m0, v0);
    _mm512_mask_storeu_ps(yt + 16, m1, v1);
  }
}

__mmask16 rowMask(Index valid) noexcept {
  if (valid >= 16) return static_cast<__mmask16>(0xFFFF);
  if (valid <= 0) return 0;
  return static_cast<__mmask16>((1u << valid) - 1u);
}

}  // namespace

__attribute__((target("avx512f,avx512bf16"))) void panelsAvx512Bf16(
    const PanelArgsBf16& a) noexcept {
  const Index K2 = a.k2;
  const Index tiles = (a.n + kTileTokens - 1) / kTileTokens;
  for (Index p = a.panel_begin; p < a.panel_end; ++p) {
    const Index r0 = p * kPanelRows;
    const Index nr = minIndex(kPanelRows, a.rows - r0);
    const __mmask16 m0 = rowMask(nr), m1 = rowMask(nr - 16);
    const std::uint32_t* wp = a.w + p * a.panel_stride;
    // kBlockK pair columns: the same 128 KiB of a panel as the FP32 kernel's block.
    for (Index k0 = 0; k0 < K2; k0 += kBlockK) {
      const Index kc = minIndex(kBlockK, K2 - k0);
      const bool first = k0 == 0;
      const std::uint32_t* next = k0 + kc < K2          ? wp + (k0 + kc) * kPanelRows
                                  : p + 1 < a.panel_end ? wp + a.panel_stride
                                                        : nullptr;
      const Index next_kc = k0 + kc < K2 ? minIndex(kBlockK, K2 - k0 - kc) : minIndex(kBlockK, K2);
      const auto next_bytes = static_cast<Index>(next_kc * kPanelRows * sizeof(std::uint32_t));
      for (Index tile = 0; tile < tiles; ++tile) {
        const Index t0 = tile * kTileTokens;
        microKernelBf16(wp + k0 * kPanelRows, a.xp + tile * K2 * kTileTokens + k0 * kTileTokens, kc,
                        a.y + t0 * a.ldy + r0, a.ldy,
                        static_cast<int>(minIndex(kTileTokens, a.n - t0)), m0, m1,
                        first && a.bias != nullptr ? a.bias + r0 : nullptr, a.accumulate || !first,
                        nextBlockShare(next, next_bytes, tile, tiles, kc));
      }
    }
  }
}

}  // namespace drift::policy::kernels
