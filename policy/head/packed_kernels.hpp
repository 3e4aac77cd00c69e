#pragma once
// The ISA-specific halves of packedGemm(): the loops over weight panels and token tiles.
// This header and the kernel TUs include no Eigen and no inline template code, so compiling
// their functions for AVX2 or AVX-512 cannot leak wide instructions into a shared symbol
// (see isa.hpp). Only packed_gemm.cpp calls them, after checking activeIsa().

#include <cstddef>
#include <cstdint>

namespace drift::policy::kernels {

inline constexpr std::ptrdiff_t kPanelRows = 32;   // rows of W per packed panel
inline constexpr std::ptrdiff_t kTileTokens = 14;  // token columns per packed tile
inline constexpr std::ptrdiff_t kBlockK = 1024;    // k-blocking: a panel block stays in L2

// With 1 + H = 41 tokens a panel block is used by 3 tiles: the first streams it from memory,
// the other two find it in L2. Left alone, the first tile waits on memory while the other two
// leave the memory bus idle; so tiles after the first prefetch the next panel block into L2
// (one share of its cache lines per tile, `step` lines per k), and the first tile of every
// block finds it there. __builtin_prefetch needs no ISA and cannot fault. Used by the BF16
// kernel, whose half-size weights make two k per instruction as memory-hungry per cycle as
// the FP32 kernel but which measured 13 % less CPU time per 4096 x 1024 x 41 product with it;
// the FP32 kernel measured 4 % more with it and does not prefetch.
struct Prefetch {
  const char* p = nullptr;   // first line of this tile's share
  std::ptrdiff_t step = 0;   // lines per k
  std::ptrdiff_t lines = 0;  // lines of this tile's share

  void at(std::ptrdiff_t k) const noexcept {
    for (std::ptrdiff_t j = k * step, e = j + step < lines ? j + step : lines; j < e; ++j)
      __builtin_prefetch(p + j * 64, 0, 2);
  }
};

// Tile `tile` of `tiles` over kc k of the current block; the next block holds next_bytes
// (nullptr: there is none in this call).
inline Prefetch nextBlockShare(const void* next, std::ptrdiff_t next_bytes, std::ptrdiff_t tile,
                               std::ptrdiff_t tiles, std::ptrdiff_t kc) noexcept {
  if (next == nullptr || tile == 0 || kc <= 0) return {};
  const std::ptrdiff_t total = (next_bytes + 63) / 64;
  const std::ptrdiff_t share = (total + tiles - 2) / (tiles - 1);
  const std::ptrdiff_t first = (tile - 1) * share;
  if (first >= total) return {};
  const std::ptrdiff_t lines = total - first < share ? total - first : share;
  return Prefetch{static_cast<const char*>(next) + first * 64, (lines + kc - 1) / kc, lines};
}

// The product covers W's columns [k_begin, k_begin + k) (a K-split layer gives each worker
// a slice of the reduction); `w` points at column k_begin of panel 0.
struct PanelArgs {
  const float* w;               // packed weights [panel][K][32], padding rows zero
  std::ptrdiff_t panel_stride;  // floats from one panel to the next (K * 32)
  std::ptrdiff_t k;             // depth of this product
  std::ptrdiff_t rows;          // W's rows
  const float* bias;            // [rows], or null
  const float* xp;              // packed tokens [tile][k][14], padding tokens zero
  std::ptrdiff_t n;             // valid token columns
  float* y;                     // column-major output, leading dimension ldy
  std::ptrdiff_t ldy;
  std::ptrdiff_t panel_begin;
  std::ptrdiff_t panel_end;
  bool accumulate;
};

// The BF16 twin for VDPBF16PS: one uint32 holds a bf16 pair of consecutive k (the lower k in
// the low half), so weights are [panel][K2][32] pairs and tokens [tile][k2][14] pairs, the
// FP32 layout with K2 = ceil(K / 2) pair columns (an odd K is padded with a zero column).
struct PanelArgsBf16 {
  const std::uint32_t* w;       // at pair column k_begin / 2 of panel 0
  std::ptrdiff_t panel_stride;  // pairs from one panel to the next (K2 * 32)
  std::ptrdiff_t k2;            // pair columns of this product
  std::ptrdiff_t rows;
  const float* bias;
  const std::uint32_t* xp;
  std::ptrdiff_t n;
  float* y;
  std::ptrdiff_t ldy;
  std::ptrdiff_t panel_begin;
  std::ptrdiff_t panel_end;
  bool accumulate;
};

// y rows of panels [panel_begin, panel_end) (+)= W x + bias. RT-safe, allocation-free;
// callable only on a CPU with the named ISA.
void panelsAvx512(const PanelArgs& a) noexcept;
void panelsAvx2(const PanelArgs& a) noexcept;
void panelsAvx512Bf16(const PanelArgsBf16& a) noexcept;
// dst[tile][k][14] = x(k, t), zero for padding tokens; x column-major with leading dimension
// ldx (pack_tokens_avx512.cpp, AVX-512F).
void packTokensAvx512(const float* x, std::ptrdiff_t ldx, std::ptrdiff_t k, std::ptrdiff_t n,
                      float* dst) noexcept;
// packPanels() for the two layouts attention packs (pack_tokens_avx512.cpp): rows strided by
// rs with contiguous k (Row), or contiguous rows with k strided by cs (Column); dst
// [panel][k][32], zero rows past `rows`. The Bf16 variants write [panel][k2][32] pairs as
// packPanelsBf16() (AVX512_BF16; FP32 denormals become zero, as VCVTNE2PS2BF16 does).
void packRowPanelsAvx512(const float* a, std::ptrdiff_t rs, std::ptrdiff_t rows, std::ptrdiff_t k,
                         float* dst) noexcept;
void packRowPanelsAvx512Bf16(const float* a, std::ptrdiff_t rs, std::ptrdiff_t rows,
                             std::ptrdiff_t k, std::uint32_t* dst) noexcept;
void packColumnPanelsAvx512(const float* a, std::ptrdiff_t cs, std::ptrdiff_t rows,
                            std::ptrdiff_t k, float* dst) noexcept;
void packColumnPanelsAvx512Bf16(const float* a, std::ptrdiff_t cs, std::ptrdiff_t rows,
                                std::ptrdiff_t k, std::uint32_t* dst) noexcept;
// dst[tile][k2][14] = bf16 pairs (x(2 k2, t), x(2 k2 + 1, t)) rounded to nearest even (inputs
// that are FP32 denormals become zero, as VCVTNE2PS2BF16 does), a zero high half past an odd
// k, zero pairs for padding tokens; x column-major with leading dimension ldx. AVX512_BF16.
void packTokensAvx512Bf16(const float* x, std::ptrdiff_t ldx, std::ptrdiff_t k, std::ptrdiff_t n,
                          std::uint32_t* dst) noexcept;

// Column-major, leading dimension ld (vector_math_avx512.cpp; AVX-512F). In place, per
// column c: s = exp(scale (s - max s)) / sum, as torch's softmax of scale * s.
void softmaxColsAvx512(float* s, std::ptrdiff_t rows, std::ptrdiff_t cols, std::ptrdiff_t ld,
                       float scale) noexcept;
// In place: y = 0.5 y (1 + tanh(sqrt(2/pi) (y + 0.044715 y^3))), torch's approximate="tanh".
void geluTanhAvx512(float* y, std::ptrdiff_t rows, std::ptrdiff_t cols, std::ptrdiff_t ld) noexcept;

// Residual update and LayerNorm of a column-major [rows, cols] stream (AVX-512F). With
// n_parts > 0: x_out = (x + (parts[0] + ... + parts[n_parts - 1])) + bias (bias may be null),
// then y = LayerNorm(x_out); with n_parts == 0: y = LayerNorm(x) (x_out unused). LayerNorm
// as torch: mean, two-pass variance over the rows, (v - mean) / sqrt(var + eps) gamma + beta.
// x_out may be x; y must not alias x or x_out unless n_parts == 0 (then y may be x).
struct ResidualNormArgs {
  const float* x;
  float* x_out;
  std::ptrdiff_t ldx;         // of x and x_out
  const float* const* parts;  // n_parts pointers, leading dimension ldp
  int n_parts;
  std::ptrdiff_t ldp;
  const float* bias;   // [rows] or null
  const float* gamma;  // [rows]
  const float* beta;   // [rows]
  float eps;
  float* y;
  std::ptrdiff_t ldy;
  std::ptrdiff_t rows;
  std::ptrdiff_t cols;
};
void residualLayerNormAvx512(const ResidualNormArgs& a) noexcept;

}  // namespace drift::policy::kernels
