// AVX-512 versions of the head's elementwise work between GEMMs: the softmax of attention
// and the tanh-GELU of the FFN. With the GEMMs on packed kernels these were the largest
// baseline (SSE2 Eigen) code left in a forward pass. Compiled for baseline x86-64 like the
// rest; only the functions below carry target("avx512f"), and they call nothing but
// intrinsics (always inlined) and each other (see isa.hpp).
#include <immintrin.h>

#include "policy/head/packed_kernels.hpp"

namespace drift::policy::kernels {

namespace {

using Index = std::ptrdiff_t;

__mmask16 tailMask(Index valid) noexcept {
  return valid >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << valid) - 1u);
}

// exp(x) to ~1 ulp: x = n ln2 + r with |r| <= ln2 / 2 (ln2 split in two for exact
// products), exp(r) by the degree-5 Cephes polynomial that Eigen's pexp uses, times 2^n by
// VSCALEFPS. x is clamped to [-88.38, 88.38], where exp stays finite and non-zero.
__attribute__((target("avx512f"))) __m512 expPs(__m512 x) noexcept {
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-88.3762626647949f)),
                    _mm512_set1_ps(88.3762626647949f));
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.9875691500E-4f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.3981999507E-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073E-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894E-2f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459E-1f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201E-1f));
  const __m512 r2 = _mm512_mul_ps(r, r);
  p = _mm512_fmadd_ps(p, r2, _mm512_add_ps(r, _mm512_set1_ps(1.0f)));
  return _mm512_scalef_ps(p, n);
}

}  // namespace

__attribute__((target("avx512f"))) void softmaxColsAvx512(float* s, Index rows, Index cols,
                                                          Index ld, float scale) noexcept {
  const __m512 sc = _mm512_set1_ps(scale);
  for (Index c = 0; c < cols; ++c) {
    float* col = s + c * ld;
    __m512 m = _mm512_set1_ps(-__builtin_inff());
    for (Index r = 0; r < rows; r += 16)
      m = _mm512_max_ps(m, _mm512_mask_loadu_ps(m, tailMask(rows - r), col + r));
    const __m512 mx = _mm512_set1_ps(_mm512_reduce_max_ps(m));
    __m512 sum = _mm512_setzero_ps();
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      const __m512 e =
          expPs(_mm512_mul_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(k, col + r), mx), sc));
      _mm512_mask_storeu_ps(col + r, k, e);
      sum = _mm512_add_ps(sum, _mm512_maskz_mov_ps(k, e));
    }
    const __m512 inv = _mm512_set1_ps(1.0f / _mm512_reduce_add_ps(sum));
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      _mm512_mask_storeu_ps(col + r, k, _mm512_mul_ps(_mm512_maskz_loadu_ps(k, col + r), inv));
    }
  }
}

__attribute__((target("avx512f"))) void geluTanhAvx512(float* y, Index rows, Index cols,
                                                       Index ld) noexcept {
  // 0.5 a (1 + tanh(u)) = a / (1 + exp(-2u)), u = sqrt(2/pi) (a + 0.044715 a^3): the same
  // function without tanh's cancellation near zero.
  const __m512 c2 = _mm512_set1_ps(-2.0f * 0.7978845608028654f);
  const __m512 c3 = _mm512_set1_ps(0.044715f);
  const __m512 one = _mm512_set1_ps(1.0f);
  for (Index c = 0; c < cols; ++c) {
    float* col = y + c * ld;
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      const __m512 a = _mm512_maskz_loadu_ps(k, col + r);
      const __m512 u = _mm512_fmadd_ps(_mm512_mul_ps(c3, a), _mm512_mul_ps(a, a), a);
      const __m512 e = expPs(_mm512_mul_ps(c2, u));
      _mm512_mask_storeu_ps(col + r, k, _mm512_div_ps(a, _mm512_add_ps(one, e)));
    }
  }
}

__attribute__((target("avx512f"))) void residualLayerNormAvx512(
    const ResidualNormArgs& a) noexcept {
  const Index rows = a.rows;
  const float inv_rows = 1.0f / static_cast<float>(rows);
  for (Index c = 0; c < a.cols; ++c) {
    const float* xin = a.x + c * a.ldx;
    float* xout = a.n_parts > 0 ? a.x_out + c * a.ldx : nullptr;
    if (c + 1 < a.cols) {
      // The other workers' partials come from their caches, one line at a time unless asked
      // for ahead: request the next column's lines of every part before this column's adds.
      for (int j = 0; j < a.n_parts; ++j) {
        const char* next = reinterpret_cast<const char*>(a.parts[j] + (c + 1) * a.ldp);
        for (Index b = 0; b < rows * static_cast<Index>(sizeof(float)); b += 64)
          _mm_prefetch(next + b, _MM_HINT_T0);
      }
    }
    // Pass 1: the residual update (stored) and the column's sum.
    __m512 sum = _mm512_setzero_ps();
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      __m512 v = _mm512_maskz_loadu_ps(k, xin + r);
      if (xout != nullptr) {
        // (x + (p_0 + p_1 + ...)) + bias: the order of the Eigen code this replaces.
        __m512 t = _mm512_maskz_loadu_ps(k, a.parts[0] + c * a.ldp + r);
        for (int j = 1; j < a.n_parts; ++j)
          t = _mm512_add_ps(t, _mm512_maskz_loadu_ps(k, a.parts[j] + c * a.ldp + r));
        v = _mm512_add_ps(v, t);
        if (a.bias != nullptr) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(k, a.bias + r));
        _mm512_mask_storeu_ps(xout + r, k, v);
      }
      sum = _mm512_add_ps(sum, v);
    }
    const float* col = xout != nullptr ? xout : xin;
    const __m512 mean = _mm512_set1_ps(_mm512_reduce_add_ps(sum) * inv_rows);
    // Pass 2: two-pass variance, as torch, so that a large mean does not cancel precision.
    __m512 sq = _mm512_setzero_ps();
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      const __m512 dv = _mm512_maskz_sub_ps(k, _mm512_maskz_loadu_ps(k, col + r), mean);
      sq = _mm512_fmadd_ps(dv, dv, sq);
    }
    const float var = _mm512_reduce_add_ps(sq) * inv_rows;
    const __m512 inv = _mm512_set1_ps(1.0f / __builtin_sqrtf(var + a.eps));
    float* y = a.y + c * a.ldy;
    for (Index r = 0; r < rows; r += 16) {
      const __mmask16 k = tailMask(rows - r);
      const __m512 dv = _mm512_mul_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(k, col + r), mean), inv);
      const __m512 o = _mm512_fmadd_ps(dv, _mm512_maskz_loadu_ps(k, a.gamma + r),
                                       _mm512_maskz_loadu_ps(k, a.beta + r));
      _mm512_mask_storeu_ps(y + r, k, o);
    }
  }
}

}  // namespace drift::policy::kernels
