// AVX2 + FMA kernel of packedGemm() over the same packed layout as the AVX-512 one: each
// 32-row panel is done as two halves of 16 rows (2 ymm) times groups of up to 6 tokens of a
// 14-token tile, 12 accumulators + 2 weights + 1 broadcast of the 16 ymm registers.
// Compiled for baseline x86-64 like the rest; only the functions below carry
// target("avx2,fma"), and they call nothing but intrinsics (always inlined) and each other.
#include <immintrin.h>

#include "policy/head/packed_kernels.hpp"

namespace drift::policy::kernels {

namespace {

using Index = std::ptrdiff_t;

constexpr Index minIndex(Index a, Index b) noexcept {
  return a < b ? a : b;
}
constexpr int kGroup = 6;

// 16 rows (vr of them valid) x NT tokens (nt of them stored) over k in [0, kc).
template <int NT>
__attribute__((target("avx2,fma"))) void halfKernel(const float* wp, const float* xp, Index kc,
                                                    float* y, Index ldy, int nt, Index vr,
                                                    const float* bias, bool load_y) noexcept {
  __m256 a0[NT], a1[NT];
#pragma GCC unroll 6
  for (int t = 0; t < NT; ++t) {
    a0[t] = _mm256_setzero_ps();
    a1[t] = _mm256_setzero_ps();
  }
  for (Index k = 0; k < kc; ++k) {
    const __m256 w0 = _mm256_loadu_ps(wp + k * kPanelRows);
    const __m256 w1 = _mm256_loadu_ps(wp + k * kPanelRows + 8);
    const float* xk = xp + k * kTileTokens;
#pragma GCC unroll 6
    for (int t = 0; t < NT; ++t) {
      const __m256 xb = _mm256_broadcast_ss(xk + t);
      a0[t] = _mm256_fmadd_ps(xb, w0, a0[t]);
      a1[t] = _mm256_fmadd_ps(xb, w1, a1[t]);
    }
  }
  alignas(32) float b[16] = {};
  if (bias) {
    for (Index r = 0; r < vr; ++r)
      b[r] = bias[r];
  }
  const __m256 b0 = _mm256_load_ps(b), b1 = _mm256_load_ps(b + 8);
  for (int t = 0; t < nt; ++t) {
    float* yt = y + t * ldy;
    const __m256 v0 = _mm256_add_ps(a0[t], b0);
    const __m256 v1 = _mm256_add_ps(a1[t], b1);
    if (vr == 16) {
      _mm256_storeu_ps(yt, load_y ? _mm256_add_ps(v0, _mm256_loadu_ps(yt)) : v0);
      _mm256_storeu_ps(yt + 8, load_y ? _mm256_add_ps(v1, _mm256_loadu_ps(yt + 8)) : v1);
    } else {
      // A panel's last rows: through a buffer so that nothing past row vr is touched.
      alignas(32) float v[16];
      _mm256_store_ps(v, v0);
      _mm256_store_ps(v + 8, v1);
      for (Index r = 0; r < vr; ++r)
        yt[r] = load_y ? yt[r] + v[r] : v[r];
    }
  }
}

}  // namespace

__attribute__((target("avx2,fma"))) void panelsAvx2(const PanelArgs& a) noexcept {
  const Index K = a.k;
  const Index tiles = (a.n + kTileTokens - 1) / kTileTokens;
  for (Index p = a.panel_begin; p < a.panel_end; ++p) {
    const Index r0 = p * kPanelRows;
    const Index nr = minIndex(kPanelRows, a.rows - r0);
    const float* wp = a.w + p * a.panel_stride;
    for (Index half = 0; half < 2; ++half) {
      const Index vr = minIndex(16, nr - 16 * half);
      if (vr <= 0) break;
      const Index rh = r0 + 16 * half;
      for (Index k0 = 0; k0 < K; k0 += kBlockK) {
        const Index kc = minIndex(kBlockK, K - k0);
        const bool first = k0 == 0;
        const float* wk = wp + k0 * kPanelRows + 16 * half;
        const float* bias = first && a.bias != nullptr ? a.bias + rh : nullptr;
        const bool load_y = a.accumulate || !first;
        for (Index tile = 0; tile < tiles; ++tile) {
          const Index t0 = tile * kTileTokens;
          const Index nt = minIndex(kTileTokens, a.n - t0);
          const float* xt = a.xp + tile * K * kTileTokens + k0 * kTileTokens;
          float* yt = a.y + t0 * a.ldy + rh;
          // 14 = 6 + 6 + 2 tokens; padding tokens of the tile are computed, not stored.
          for (Index g = 0; g < nt; g += kGroup) {
            const int store = static_cast<int>(minIndex(kGroup, nt - g));
            if (g + kGroup <= kTileTokens) {
              halfKernel<kGroup>(wk, xt + g, kc, yt + g * a.ldy, a.ldy, store, vr, bias, load_y);
            } else {
              halfKernel<kTileTokens % kGroup>(wk, xt + g, kc, yt + g * a.ldy, a.ldy, store, vr,
                                               bias, load_y);
            }
          }
        }
      }
    }
  }
}

}  // namespace drift::policy::kernels
