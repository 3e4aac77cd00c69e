// AVX-512 kernel of packedGemm(): a 32 x 14 tile of outputs in 28 zmm accumulators.
// Compiled for baseline x86-64 like the rest; only the functions below carry
// target("avx512f"), and they call nothing but intrinsics (always inlined) and each other.
#include <immintrin.h>

#include "policy/head/packed_kernels.hpp"

namespace drift::policy::kernels {

namespace {

using Index = std::ptrdiff_t;

constexpr Index minIndex(Index a, Index b) noexcept {
  return a < b ? a : b;
}

// acc(32 x 14) = W panel rows x packed tokens over k in [0, kc); then y (+)= acc (+ bias).
// Tokens >= nt and rows outside the row masks are not stored.
__attribute__((target("avx512f"))) void microKernel(const float* wp, const float* xp, Index kc,
                                                    float* y, Index ldy, int nt, __mmask16 m0,
                                                    __mmask16 m1, const float* bias,
                                                    bool load_y) noexcept {
  __m512 a0[kTileTokens], a1[kTileTokens];
#pragma GCC unroll 14
  for (int t = 0; t < kTileTokens; ++t) {
    a0[t] = _mm512_setzero_ps();
    a1[t] = _mm512_setzero_ps();
  }
  for (Index k = 0; k < kc; ++k) {
    const __m512 w0 = _mm512_load_ps(wp + k * kPanelRows);
    const __m512 w1 = _mm512_load_ps(wp + k * kPanelRows + 16);
    const float* xk = xp + k * kTileTokens;
#pragma GCC unroll 14
    for (int t = 0; t < kTileTokens; ++t) {
      const __m512 xb = _mm512_set1_ps(xk[t]);
      a0[t] = _mm512_fmadd_ps(xb, w0, a0[t]);
      a1[t] = _mm512_fmadd_ps(xb, w1, a1[t]);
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

__attribute__((target("avx512f"))) void panelsAvx512(const PanelArgs& a) noexcept {
  const Index K = a.k;
  const Index tiles = (a.n + kTileTokens - 1) / kTileTokens;
  for (Index p = a.panel_begin; p < a.panel_end; ++p) {
    const Index r0 = p * kPanelRows;
    const Index nr = minIndex(kPanelRows, a.rows - r0);
    const __mmask16 m0 = rowMask(nr), m1 = rowMask(nr - 16);
    const float* wp = a.w + p * a.panel_stride;
    for (Index k0 = 0; k0 < K; k0 += kBlockK) {
      const Index kc = minIndex(kBlockK, K - k0);
      const bool first = k0 == 0;
      for (Index tile = 0; tile < tiles; ++tile) {
        const Index t0 = tile * kTileTokens;
        microKernel(wp + k0 * kPanelRows, a.xp + tile * K * kTileTokens + k0 * kTileTokens, kc,
                    a.y + t0 * a.ldy + r0, a.ldy, static_cast<int>(minIndex(kTileTokens, a.n - t0)),
                    m0, m1, first && a.bias != nullptr ? a.bias + r0 : nullptr,
                    a.accumulate || !first);
      }
    }
  }
}

}  // namespace drift::policy::kernels
