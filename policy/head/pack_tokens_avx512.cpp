// AVX-512 token packing for the packed kernels: the token columns of x (column-major, one
// token per column) into [tile][k][14] floats or [tile][k2][14] bf16 pairs, the layout the
// kernels broadcast from. Packing is a transpose of each tile's 14 columns; doing it 16 k at a
// time in registers replaces 14 scalar stores per k (a strided scatter) by one masked store.
// Compiled for baseline x86-64 like the rest; only the functions below carry target
// attributes, and they call nothing but intrinsics (always inlined) and each other (isa.hpp).
#include <immintrin.h>

#include "policy/head/packed_kernels.hpp"

namespace drift::policy::kernels {

namespace {

using Index = std::ptrdiff_t;

constexpr Index minIndex(Index a, Index b) noexcept {
  return a < b ? a : b;
}

__mmask16 laneMask(Index valid) noexcept {
  if (valid >= 16) return static_cast<__mmask16>(0xFFFF);
  if (valid <= 0) return 0;
  return static_cast<__mmask16>((1u << valid) - 1u);
}

// In place: r[j] lane t = r[t] lane j before (32-bit lanes).
__attribute__((target("avx512f"), always_inline)) inline void transpose16(__m512i r[16]) noexcept {
  __m512i t[16];
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_epi32(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_epi32(r[i], r[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    r[i] = _mm512_unpacklo_epi64(t[i], t[i + 2]);
    r[i + 1] = _mm512_unpackhi_epi64(t[i], t[i + 2]);
    r[i + 2] = _mm512_unpacklo_epi64(t[i + 1], t[i + 3]);
    r[i + 3] = _mm512_unpackhi_epi64(t[i + 1], t[i + 3]);
  }
  // r[4q + m] holds, per 128-bit lane L, rows 4q..4q+3 of column 4L + m.
  for (int q = 0; q < 2; ++q) {
    for (int m = 0; m < 4; ++m) {
      t[8 * q + m] = _mm512_shuffle_i32x4(r[8 * q + m], r[8 * q + 4 + m], 0x88);
      t[8 * q + 4 + m] = _mm512_shuffle_i32x4(r[8 * q + m], r[8 * q + 4 + m], 0xDD);
    }
  }
  for (int m = 0; m < 8; ++m) {
    r[m] = _mm512_shuffle_i32x4(t[m], t[8 + m], 0x88);
    r[8 + m] = _mm512_shuffle_i32x4(t[m], t[8 + m], 0xDD);
  }
}

}  // namespace

__attribute__((target("avx512f"))) void packTokensAvx512(const float* x, Index ldx, Index k,
                                                         Index n, float* dst) noexcept {
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
  const auto store = static_cast<__mmask16>((1u << kTileTokens) - 1u);
  for (Index tile = 0; tile < tiles; ++tile) {
    float* d = dst + tile * k * kTileTokens;
    const Index t0 = tile * kTileTokens;
    const Index nt = minIndex(kTileTokens, n - t0);
    for (Index k0 = 0; k0 < k; k0 += 16) {
      const __mmask16 km = laneMask(k - k0);
      __m512i r[16];
      for (Index t = 0; t < 16; ++t) {
        r[t] = t < nt ? _mm512_castps_si512(_mm512_maskz_loadu_ps(km, x + (t0 + t) * ldx + k0))
                      : _mm512_setzero_si512();
      }
      transpose16(r);
      const Index nk = minIndex(16, k - k0);
      for (Index j = 0; j < nk; ++j)
        _mm512_mask_storeu_epi32(d + (k0 + j) * kTileTokens, store, r[j]);
    }
  }
}

__attribute__((target("avx512f,avx512bf16"))) void packTokensAvx512Bf16(
    const float* x, Index ldx, Index k, Index n, std::uint32_t* dst) noexcept {
  const Index k2 = (k + 1) / 2;
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
  const auto store = static_cast<__mmask16>((1u << kTileTokens) - 1u);
  for (Index tile = 0; tile < tiles; ++tile) {
    std::uint32_t* d = dst + tile * k2 * kTileTokens;
    const Index t0 = tile * kTileTokens;
    const Index nt = minIndex(kTileTokens, n - t0);
    for (Index j0 = 0; j0 < k2; j0 += 16) {
      // 32 k -> 16 pairs per token; masked loads read nothing past k and zero the pad.
      const Index kb = 2 * j0;
      const __mmask16 mlo = laneMask(k - kb), mhi = laneMask(k - kb - 16);
      __m512i r[16];
      for (Index t = 0; t < 16; ++t) {
        if (t >= nt) {
          r[t] = _mm512_setzero_si512();
          continue;
        }
        const float* src = x + (t0 + t) * ldx + kb;
        const __m512 lo = _mm512_maskz_loadu_ps(mlo, src);
        const __m512 hi = _mm512_maskz_loadu_ps(mhi, src + 16);
        r[t] = reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo));
      }
      transpose16(r);
      const Index nj = minIndex(16, k2 - j0);
      for (Index j = 0; j < nj; ++j)
        _mm512_mask_storeu_epi32(d + (j0 + j) * kTileTokens, store, r[j]);
    }
  }
}

}  // namespace drift::policy::kernels
