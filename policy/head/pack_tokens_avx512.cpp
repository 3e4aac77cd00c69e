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

// dst[tile][k][width] = x(k, width tile + t), zero past n: each tile's columns in groups of
// 16 (width 14: one group of 14; width 32: two groups), 16 k at a time.
__attribute__((target("avx512f"))) void packF32(const float* x, Index ldx, Index k, Index n,
                                                Index width, float* dst) noexcept {
  const Index tiles = (n + width - 1) / width;
  for (Index tile = 0; tile < tiles; ++tile) {
    float* d = dst + tile * k * width;
    for (Index g = 0; g < width; g += 16) {
      const Index t0 = tile * width + g;
      const Index nt = minIndex(minIndex(16, width - g), n - t0);
      const __mmask16 store = laneMask(minIndex(16, width - g));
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
          _mm512_mask_storeu_epi32(d + (k0 + j) * width + g, store, r[j]);
      }
    }
  }
}

// The same as bf16 pairs of consecutive k: dst[tile][k2][width].
__attribute__((target("avx512f,avx512bf16"))) void packBf16(const float* x, Index ldx, Index k,
                                                            Index n, Index width,
                                                            std::uint32_t* dst) noexcept {
  const Index k2 = (k + 1) / 2;
  const Index tiles = (n + width - 1) / width;
  for (Index tile = 0; tile < tiles; ++tile) {
    std::uint32_t* d = dst + tile * k2 * width;
    for (Index g = 0; g < width; g += 16) {
      const Index t0 = tile * width + g;
      const Index nt = minIndex(minIndex(16, width - g), n - t0);
      const __mmask16 store = laneMask(minIndex(16, width - g));
      for (Index j0 = 0; j0 < k2; j0 += 16) {
        // 32 k -> 16 pairs per column; masked loads read nothing past k and zero the pad.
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
          _mm512_mask_storeu_epi32(d + (j0 + j) * width + g, store, r[j]);
      }
    }
  }
}

// 16 floats rounded to bf16 (nearest even), as the low 16 bits of 16 lanes.
__attribute__((target("avx512f,avx512bf16"), always_inline)) inline __m512i bf16Bits(
    __m512 v) noexcept {
  return _mm512_cvtepu16_epi32(reinterpret_cast<__m256i>(_mm512_cvtneps_pbh(v)));
}

}  // namespace

__attribute__((target("avx512f"))) void packTokensAvx512(const float* x, Index ldx, Index k,
                                                         Index n, float* dst) noexcept {
  packF32(x, ldx, k, n, kTileTokens, dst);
}

__attribute__((target("avx512f,avx512bf16"))) void packTokensAvx512Bf16(
    const float* x, Index ldx, Index k, Index n, std::uint32_t* dst) noexcept {
  packBf16(x, ldx, k, n, kTileTokens, dst);
}

__attribute__((target("avx512f"))) void packRowPanelsAvx512(const float* a, Index rs, Index rows,
                                                            Index k, float* dst) noexcept {
  packF32(a, rs, k, rows, kPanelRows, dst);
}

__attribute__((target("avx512f,avx512bf16"))) void packRowPanelsAvx512Bf16(
    const float* a, Index rs, Index rows, Index k, std::uint32_t* dst) noexcept {
  packBf16(a, rs, k, rows, kPanelRows, dst);
}

__attribute__((target("avx512f"))) void packColumnPanelsAvx512(const float* a, Index cs, Index rows,
                                                               Index k, float* dst) noexcept {
  const Index panels = (rows + kPanelRows - 1) / kPanelRows;
  for (Index p = 0; p < panels; ++p) {
    const Index r0 = p * kPanelRows;
    const __mmask16 m0 = laneMask(rows - r0), m1 = laneMask(rows - r0 - 16);
    float* d = dst + p * k * kPanelRows;
    for (Index kk = 0; kk < k; ++kk) {
      const float* src = a + r0 + kk * cs;
      _mm512_storeu_ps(d + kk * kPanelRows, _mm512_maskz_loadu_ps(m0, src));
      _mm512_storeu_ps(d + kk * kPanelRows + 16, _mm512_maskz_loadu_ps(m1, src + 16));
    }
  }
}

__attribute__((target("avx512f,avx512bf16"))) void packColumnPanelsAvx512Bf16(
    const float* a, Index cs, Index rows, Index k, std::uint32_t* dst) noexcept {
  const Index panels = (rows + kPanelRows - 1) / kPanelRows;
  const Index k2 = (k + 1) / 2;
  for (Index p = 0; p < panels; ++p) {
    const Index r0 = p * kPanelRows;
    std::uint32_t* d = dst + p * k2 * kPanelRows;
    for (Index h = 0; h < 2; ++h) {
      const __mmask16 m = laneMask(rows - r0 - 16 * h);
      for (Index j = 0; j < k2; ++j) {
        const float* lo = a + r0 + 16 * h + 2 * j * cs;
        const __m512i l = bf16Bits(_mm512_maskz_loadu_ps(m, lo));
        const __m512i u =
            2 * j + 1 < k ? bf16Bits(_mm512_maskz_loadu_ps(m, lo + cs)) : _mm512_setzero_si512();
        _mm512_storeu_si512(d + j * kPanelRows + 16 * h,
                            _mm512_or_si512(l, _mm512_slli_epi32(u, 16)));
      }
    }
  }
}

}  // namespace drift::policy::kernels
