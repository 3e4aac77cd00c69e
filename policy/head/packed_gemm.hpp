#pragma once
// The head's per-request linear layers as a register-tiled AVX-512 (or AVX2 + FMA) GEMM
// over weights packed once at load; the kernel is chosen at run time (isa.hpp).
//
// Why not Eigen's GEMM here: the head multiplies big weights W [out, in] by only 1 + H = 41
// token columns. Eigen re-packs W on every call and is tuned for square products; on this
// shape it ran at about a third of the machine's measured SGEMM rate (BENCHMARKS.md).
// Packing W once at load into panels of 32 output rows ([panel][in][32]) lets the kernel
// stream each weight once per call from contiguous memory while a 32 x 14 tile of outputs
// stays in 28 zmm registers; the token columns are packed per call into [tile][in][14] so
// that the broadcasts read contiguous memory.
//
// On the baseline path (packedGemmEnabled() false: a CPU without AVX2 + FMA, or
// DRIFT_ISA=baseline) pack() is a no-op and Eigen's GEMM is used instead.

#include <Eigen/Core>
#include <cstddef>
#include <memory>

#include "policy/head/isa.hpp"
#include "policy/head/packed_kernels.hpp"

namespace drift::policy {

inline constexpr Eigen::Index kPanelRows = kernels::kPanelRows;    // two zmm of output rows
inline constexpr Eigen::Index kTileTokens = kernels::kTileTokens;  // 28 accumulators of 32 zmm
inline constexpr Eigen::Index kBlockK = kernels::kBlockK;

struct AlignedFree {
  void operator()(float* p) const noexcept;
};

struct PackedMatrix {
  Eigen::Index rows = 0;  // out
  Eigen::Index cols = 0;  // in
  // [ceil(rows / 32)][cols][32], padding rows zero; 64-byte aligned (the baseline build's
  // Eigen aligns to 16 only, and a 64-byte load across two cache lines costs).
  std::unique_ptr<float[], AlignedFree> data;

  Eigen::Index panels() const { return (rows + kPanelRows - 1) / kPanelRows; }
  // Setup only (allocates).
  void pack(const Eigen::MatrixXf& w);
};

// Floats of per-worker scratch that packedGemm needs for n token columns of depth k.
inline Eigen::Index packedScratchSize(Eigen::Index k, Eigen::Index n) {
  return ((n + kTileTokens - 1) / kTileTokens) * kTileTokens * k;
}

// For output rows of panels [panel_begin, panel_end):
//   y(r, t) = (accumulate ? y(r, t) : 0) + sum_k W(r, k) x(k, t) + bias(r),  t < n.
// x and y are column-major with leading dimensions ldx and ldy; scratch holds at least
// packedScratchSize(w.cols, n) floats, 64-byte aligned, owned by the calling worker.
// RT-safe, allocation-free. Only when packedGemmEnabled().
void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Eigen::Index ldx,
                Eigen::Index n, float* y, Eigen::Index ldy, Eigen::Index panel_begin,
                Eigen::Index panel_end, bool accumulate, float* scratch) noexcept;

}  // namespace drift::policy
