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

}  // namespace drift::policy::kernels
