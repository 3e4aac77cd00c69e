#pragma once
// The ISA-specific halves of packedGemm(): the loops over weight panels and token tiles.
// This header and the kernel TUs include no Eigen and no inline template code, so compiling
// their functions for AVX2 or AVX-512 cannot leak wide instructions into a shared symbol
// (see isa.hpp). Only packed_gemm.cpp calls them, after checking activeIsa().

#include <cstddef>

namespace drift::policy::kernels {

inline constexpr std::ptrdiff_t kPanelRows = 32;   // rows of W per packed panel
inline constexpr std::ptrdiff_t kTileTokens = 14;  // token columns per packed tile
inline constexpr std::ptrdiff_t kBlockK = 1024;    // k-blocking: a panel block stays in L2

struct PanelArgs {
  const float* w;       // packed weights [panel][k][32], padding rows zero
  std::ptrdiff_t k;     // depth (W's columns)
  std::ptrdiff_t rows;  // W's rows
  const float* bias;    // [rows]
  const float* xp;      // packed tokens [tile][k][14], padding tokens zero
  std::ptrdiff_t n;     // valid token columns
  float* y;             // column-major output, leading dimension ldy
  std::ptrdiff_t ldy;
  std::ptrdiff_t panel_begin;
  std::ptrdiff_t panel_end;
  bool accumulate;
};

// y rows of panels [panel_begin, panel_end) (+)= W x + bias. RT-safe, allocation-free;
// callable only on a CPU with the named ISA.
void panelsAvx512(const PanelArgs& a) noexcept;
void panelsAvx2(const PanelArgs& a) noexcept;

}  // namespace drift::policy::kernels
