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
// BF16 weights (WeightType::kBf16): with AVX512_BF16 (bf16DotEnabled()) W is stored as bf16
// pairs of consecutive k ([panel][in/2][32] pairs) and the tokens are rounded to bf16 when
// they are packed, so that each VDPBF16PS multiplies two k at once with FP32 accumulation.
// Without it the FP32 kernels run on the bf16-rounded weights (same values, FP32 storage).
//
// On the baseline path (packedGemmEnabled() false: a CPU without AVX2 + FMA, or
// DRIFT_ISA=baseline) pack() is a no-op and Eigen's GEMM is used instead.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "policy/head/isa.hpp"
#include "policy/head/packed_kernels.hpp"
#include "policy/head/weight_type.hpp"

namespace drift::policy {

inline constexpr Eigen::Index kPanelRows = kernels::kPanelRows;    // two zmm of output rows
inline constexpr Eigen::Index kTileTokens = kernels::kTileTokens;  // 28 accumulators of 32 zmm
inline constexpr Eigen::Index kBlockK = kernels::kBlockK;

// Round to the nearest bf16, ties to even (the rounding of VCVTNE2PS2BF16 and of torch's
// .to(torch.bfloat16)), as the upper 16 bits of a float. NaN stays NaN.
std::uint16_t toBf16Bits(float v) noexcept;
// The float with those upper 16 bits (exact).
float fromBf16Bits(std::uint16_t b) noexcept;
inline float roundToBf16(float v) noexcept {
  return fromBf16Bits(toBf16Bits(v));
}

struct AlignedFree {
  void operator()(void* p) const noexcept;
};

// n zero floats, 64-byte aligned. Setup only (allocates).
std::unique_ptr<float[], AlignedFree> alignedFloatZeros(std::size_t n);
// n zero bf16 pairs, 64-byte aligned. Setup only (allocates).
std::unique_ptr<std::uint32_t[], AlignedFree> alignedPairZeros(std::size_t n);

struct PackedMatrix {
  Eigen::Index rows = 0;  // out
  Eigen::Index cols = 0;  // in
  // True: `pairs` holds [ceil(rows / 32)][ceil(cols / 2)][32] bf16 pairs for the VDPBF16PS
  // kernel; false: `data` holds [ceil(rows / 32)][cols][32] floats. Padding is zero; both
  // 64-byte aligned (the baseline build's Eigen aligns to 16 only, and a 64-byte load across
  // two cache lines costs).
  bool bf16 = false;
  std::unique_ptr<float[], AlignedFree> data;
  std::unique_ptr<std::uint32_t[], AlignedFree> pairs;

  Eigen::Index panels() const { return (rows + kPanelRows - 1) / kPanelRows; }
  Eigen::Index pairCols() const { return (cols + 1) / 2; }
  // Bytes of packed weights held.
  std::size_t bytes() const;
  // Setup only (allocates). kBf16 stores bf16 pairs when bf16DotEnabled(), else the
  // bf16-rounded values as floats.
  void pack(const Eigen::MatrixXf& w, WeightType type = WeightType::kF32);
};

// Floats of per-worker scratch that packedGemm needs for n token columns of depth k.
inline Eigen::Index packedScratchSize(Eigen::Index k, Eigen::Index n) {
  return ((n + kTileTokens - 1) / kTileTokens) * kTileTokens * (k + 1);
}

// For output rows of panels [panel_begin, panel_end) and W's columns [k_begin, k_end):
//   y(r, t) = (accumulate ? y(r, t) : 0) + sum_{k in range} W(r, k) x(k - k_begin, t)
//             + bias(r),  t < n   (no bias term when bias is null).
// x holds the k_end - k_begin rows of the range; x and y are column-major with leading
// dimensions ldx and ldy; scratch holds at least packedScratchSize(k_end - k_begin, n)
// floats, 64-byte aligned, owned by the calling worker. On bf16 weights k_begin must be
// even. RT-safe, allocation-free. Only when packedGemmEnabled().
void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Eigen::Index ldx,
                Eigen::Index n, float* y, Eigen::Index ldy, Eigen::Index panel_begin,
                Eigen::Index panel_end, Eigen::Index k_begin, Eigen::Index k_end, bool accumulate,
                float* scratch) noexcept;

// The two halves of packedGemm(), for products that share their token operand (Q, K and V of
// one LayerNorm output): packTokens() writes x's n columns of depth k into scratch in the
// layout of a kernel (bf16 pairs when `bf16`, which needs bf16DotEnabled(); floats
// otherwise), and packedGemmOnPacked() multiplies w's columns [k_begin, k_end) by them, where
// k = k_end - k_begin and bf16 == w.bf16. RT-safe, allocation-free.
void packTokens(bool bf16, const float* x, Eigen::Index ldx, Eigen::Index k, Eigen::Index n,
                float* scratch) noexcept;
void packedGemmOnPacked(const PackedMatrix& w, const float* bias, const float* xp, Eigen::Index n,
                        float* y, Eigen::Index ldy, Eigen::Index panel_begin,
                        Eigen::Index panel_end, Eigen::Index k_begin, Eigen::Index k_end,
                        bool accumulate) noexcept;

// The FP32 kernel on operands packed by the caller (attention: K^T and V of a head, packed
// once per feature frame): wp is [panel][k][32] with panel_stride floats between panels and
// `rows` valid rows; otherwise as packedGemm(). Only when packedGemmEnabled().
void packedGemmF32(const float* wp, Eigen::Index panel_stride, Eigen::Index rows, const float* bias,
                   const float* x, Eigen::Index ldx, Eigen::Index k, Eigen::Index n, float* y,
                   Eigen::Index ldy, Eigen::Index panel_begin, Eigen::Index panel_end,
                   bool accumulate, float* scratch) noexcept;

// The VDPBF16PS kernel (bf16DotEnabled() only) on weights packed by packPanelsBf16() as
// [panel][k2][32] pairs with panel_stride pairs between panels, and tokens packed by
// packTokens(true, ...) of depth 2 k2 (or 2 k2 - 1). RT-safe, allocation-free.
void packedGemmBf16(const std::uint32_t* wp, Eigen::Index panel_stride, Eigen::Index rows,
                    const float* bias, const std::uint32_t* xp, Eigen::Index k2, Eigen::Index n,
                    float* y, Eigen::Index ldy, Eigen::Index panel_begin, Eigen::Index panel_end,
                    bool accumulate) noexcept;

// dst[p][k][32] = A(32 p + r, k) for r < rows (zero beyond), A(r, k) = a[r * rs + k * cs]:
// panels with a stride of k * 32 floats. dst holds ceil(rows / 32) * 32 * k floats.
// RT-safe, allocation-free.
void packPanels(const float* a, Eigen::Index rs, Eigen::Index cs, Eigen::Index rows, Eigen::Index k,
                float* dst) noexcept;

// packPanels() as bf16 pairs of consecutive k, rounded to nearest even: dst[p][j][32] =
// (A(32 p + r, 2j), A(32 p + r, 2j + 1)), a zero high half past an odd k. dst holds
// ceil(rows / 32) * 32 * ceil(k / 2) pairs. RT-safe, allocation-free.
void packPanelsBf16(const float* a, Eigen::Index rs, Eigen::Index cs, Eigen::Index rows,
                    Eigen::Index k, std::uint32_t* dst) noexcept;

}  // namespace drift::policy
