#include "policy/head/packed_gemm.hpp"

#include <algorithm>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace drift::policy {

using Index = Eigen::Index;

void PackedMatrix::pack(const Eigen::MatrixXf& w) {
  rows = w.rows();
  cols = w.cols();
  data.setZero(panels() * cols * kPanelRows);
  for (Index p = 0; p < panels(); ++p) {
    float* dst = data.data() + p * cols * kPanelRows;
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, rows - r0);
    for (Index k = 0; k < cols; ++k) {
      for (Index r = 0; r < nr; ++r)
        dst[k * kPanelRows + r] = w(r0 + r, k);
    }
  }
}

#if defined(__AVX512F__)
namespace {

// acc(32 x 14) = W panel rows x packed tokens over k in [0, kc); then y (+)= acc (+ bias).
// Tokens >= nt and rows outside the row masks are not stored.
void microKernel(const float* wp, const float* xp, Index kc, float* y, Index ldy, int nt,
                 __mmask16 m0, __mmask16 m1, const float* bias, bool load_y) noexcept {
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

void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Index ldx, Index n,
                float* y, Index ldy, Index panel_begin, Index panel_end, bool accumulate,
                float* scratch) noexcept {
  const Index K = w.cols;
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
  // Pack the token columns: scratch[tile][k][14], padding tokens zero.
  for (Index tile = 0; tile < tiles; ++tile) {
    float* dst = scratch + tile * K * kTileTokens;
    const Index t0 = tile * kTileTokens;
    const Index nt = std::min(kTileTokens, n - t0);
    for (Index t = 0; t < nt; ++t) {
      const float* src = x + (t0 + t) * ldx;
      for (Index k = 0; k < K; ++k)
        dst[k * kTileTokens + t] = src[k];
    }
    for (Index t = nt; t < kTileTokens; ++t) {
      for (Index k = 0; k < K; ++k)
        dst[k * kTileTokens + t] = 0.0f;
    }
  }
  for (Index p = panel_begin; p < panel_end; ++p) {
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, w.rows - r0);
    const __mmask16 m0 = rowMask(nr), m1 = rowMask(nr - 16);
    const float* wp = w.data.data() + p * K * kPanelRows;
    for (Index k0 = 0; k0 < K; k0 += kBlockK) {
      const Index kc = std::min(kBlockK, K - k0);
      const bool first = k0 == 0;
      for (Index tile = 0; tile < tiles; ++tile) {
        const Index t0 = tile * kTileTokens;
        microKernel(wp + k0 * kPanelRows, scratch + tile * K * kTileTokens + k0 * kTileTokens, kc,
                    y + t0 * ldy + r0, ldy, static_cast<int>(std::min(kTileTokens, n - t0)), m0, m1,
                    first ? bias + r0 : nullptr, accumulate || !first);
      }
    }
  }
}
#else
void packedGemm(const PackedMatrix&, const float*, const float*, Index, Index, float*, Index, Index,
                Index, bool, float*) noexcept {
  // Never called: LinearWeights::pack() keeps the Eigen path when kPackedGemm is false.
}
#endif

}  // namespace drift::policy
