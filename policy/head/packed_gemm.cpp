#include "policy/head/packed_gemm.hpp"

#include <algorithm>
#include <bit>
#include <new>

namespace drift::policy {

using Index = Eigen::Index;

std::uint16_t toBf16Bits(float v) noexcept {
  const auto u = std::bit_cast<std::uint32_t>(v);
  if ((u & 0x7FFFFFFFu) > 0x7F800000u) return static_cast<std::uint16_t>((u >> 16) | 0x40u);
  // Adding 0x7FFF plus the lowest kept bit rounds to nearest, ties to even; a carry into
  // the exponent is the correct round-up (to infinity past the largest finite bf16).
  return static_cast<std::uint16_t>((u + 0x7FFFu + ((u >> 16) & 1u)) >> 16);
}

float fromBf16Bits(std::uint16_t b) noexcept {
  return std::bit_cast<float>(static_cast<std::uint32_t>(b) << 16);
}

void AlignedFree::operator()(void* p) const noexcept {
  ::operator delete[](p, std::align_val_t{64});
}

namespace {
template <typename T>
std::unique_ptr<T[], AlignedFree> alignedZeros(std::size_t n) {
  auto* p = static_cast<T*>(::operator new[](n * sizeof(T), std::align_val_t{64}));
  std::fill_n(p, n, T{});
  return std::unique_ptr<T[], AlignedFree>(p);
}
}  // namespace

std::unique_ptr<float[], AlignedFree> alignedFloatZeros(std::size_t n) {
  return alignedZeros<float>(n);
}

std::unique_ptr<std::uint32_t[], AlignedFree> alignedPairZeros(std::size_t n) {
  return alignedZeros<std::uint32_t>(n);
}

std::size_t PackedMatrix::bytes() const {
  const auto panel_rows = static_cast<std::size_t>(panels() * kPanelRows);
  return bf16 ? panel_rows * static_cast<std::size_t>(pairCols()) * sizeof(std::uint32_t)
              : panel_rows * static_cast<std::size_t>(cols) * sizeof(float);
}

void PackedMatrix::pack(const Eigen::MatrixXf& w, WeightType type) {
  rows = w.rows();
  cols = w.cols();
  bf16 = type == WeightType::kBf16 && bf16DotEnabled();
  data.reset();
  pairs.reset();
  if (bf16) {
    const Index k2 = pairCols();
    pairs = alignedZeros<std::uint32_t>(static_cast<std::size_t>(panels() * k2 * kPanelRows));
    for (Index p = 0; p < panels(); ++p) {
      std::uint32_t* dst = pairs.get() + p * k2 * kPanelRows;
      const Index r0 = p * kPanelRows;
      const Index nr = std::min(kPanelRows, rows - r0);
      for (Index k = 0; k < cols; ++k) {
        const unsigned shift = (k & 1) != 0 ? 16u : 0u;
        for (Index r = 0; r < nr; ++r)
          dst[(k / 2) * kPanelRows + r] |= static_cast<std::uint32_t>(toBf16Bits(w(r0 + r, k)))
                                           << shift;
      }
    }
    return;
  }
  const bool round = type == WeightType::kBf16;
  data = alignedZeros<float>(static_cast<std::size_t>(panels() * cols * kPanelRows));
  for (Index p = 0; p < panels(); ++p) {
    float* dst = data.get() + p * cols * kPanelRows;
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, rows - r0);
    for (Index k = 0; k < cols; ++k) {
      for (Index r = 0; r < nr; ++r) {
        const float v = w(r0 + r, k);
        dst[k * kPanelRows + r] = round ? roundToBf16(v) : v;
      }
    }
  }
}

namespace {

// scratch[tile][k][14] = x(k, t), padding tokens zero.
void packTokensF32(const float* x, Index ldx, Index K, Index n, float* scratch) noexcept {
  if (activeIsa() >= Isa::kAvx512) {
    kernels::packTokensAvx512(x, ldx, K, n, scratch);
    return;
  }
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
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
}

void panelsF32(const float* wp, Index panel_stride, Index rows, const float* bias, const float* xp,
               Index k, Index n, float* y, Index ldy, Index panel_begin, Index panel_end,
               bool accumulate) noexcept {
  const kernels::PanelArgs a{wp, panel_stride, k,           rows,      bias,      xp, n,
                             y,  ldy,          panel_begin, panel_end, accumulate};
  // activeIsa() is decided once at load (pack() asked first), so this reads a constant.
  if (activeIsa() >= Isa::kAvx512) {
    kernels::panelsAvx512(a);
  } else {
    kernels::panelsAvx2(a);
  }
}

}  // namespace

void packTokens(bool bf16, const float* x, Index ldx, Index k, Index n, float* scratch) noexcept {
  if (bf16) {
    // bf16DotEnabled(): the CPU has AVX512_BF16, whose conversion packs 32 k at a time.
    kernels::packTokensAvx512Bf16(x, ldx, k, n, reinterpret_cast<std::uint32_t*>(scratch));
  } else {
    packTokensF32(x, ldx, k, n, scratch);
  }
}

void packedGemmOnPacked(const PackedMatrix& w, const float* bias, const float* xp, Index n,
                        float* y, Index ldy, Index panel_begin, Index panel_end, Index k_begin,
                        Index k_end, bool accumulate) noexcept {
  const Index K = k_end - k_begin;
  if (w.bf16) {
    // Pairs of this range; an odd range can only be the tail of an odd K (k_begin even).
    packedGemmBf16(w.pairs.get() + (k_begin / 2) * kPanelRows, w.pairCols() * kPanelRows, w.rows,
                   bias, reinterpret_cast<const std::uint32_t*>(xp), (K + 1) / 2, n, y, ldy,
                   panel_begin, panel_end, accumulate);
    return;
  }
  panelsF32(w.data.get() + k_begin * kPanelRows, w.cols * kPanelRows, w.rows, bias, xp, K, n, y,
            ldy, panel_begin, panel_end, accumulate);
}

void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Index ldx, Index n,
                float* y, Index ldy, Index panel_begin, Index panel_end, Index k_begin, Index k_end,
                bool accumulate, float* scratch) noexcept {
  packTokens(w.bf16, x, ldx, k_end - k_begin, n, scratch);
  packedGemmOnPacked(w, bias, scratch, n, y, ldy, panel_begin, panel_end, k_begin, k_end,
                     accumulate);
}

void packedGemmF32(const float* wp, Index panel_stride, Index rows, const float* bias,
                   const float* x, Index ldx, Index k, Index n, float* y, Index ldy,
                   Index panel_begin, Index panel_end, bool accumulate, float* scratch) noexcept {
  packTokensF32(x, ldx, k, n, scratch);
  panelsF32(wp, panel_stride, rows, bias, scratch, k, n, y, ldy, panel_begin, panel_end,
            accumulate);
}

void packedGemmBf16(const std::uint32_t* wp, Index panel_stride, Index rows, const float* bias,
                    const std::uint32_t* xp, Index k2, Index n, float* y, Index ldy,
                    Index panel_begin, Index panel_end, bool accumulate) noexcept {
  const kernels::PanelArgsBf16 a{wp, panel_stride, k2,          rows,      bias,      xp, n,
                                 y,  ldy,          panel_begin, panel_end, accumulate};
  kernels::panelsAvx512Bf16(a);
}

void packPanels(const float* a, Index rs, Index cs, Index rows, Index k, float* dst) noexcept {
  if (activeIsa() >= Isa::kAvx512 && (cs == 1 || rs == 1)) {
    if (cs == 1) {
      kernels::packRowPanelsAvx512(a, rs, rows, k, dst);
    } else {
      kernels::packColumnPanelsAvx512(a, cs, rows, k, dst);
    }
    return;
  }
  const Index panels = (rows + kPanelRows - 1) / kPanelRows;
  for (Index p = 0; p < panels; ++p) {
    float* d = dst + p * k * kPanelRows;
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, rows - r0);
    for (Index kk = 0; kk < k; ++kk) {
      const float* src = a + r0 * rs + kk * cs;
      float* out = d + kk * kPanelRows;
      for (Index r = 0; r < nr; ++r)
        out[r] = src[r * rs];
      for (Index r = nr; r < kPanelRows; ++r)
        out[r] = 0.0f;
    }
  }
}

void packPanelsBf16(const float* a, Index rs, Index cs, Index rows, Index k,
                    std::uint32_t* dst) noexcept {
  if (bf16DotEnabled() && (cs == 1 || rs == 1)) {
    if (cs == 1) {
      kernels::packRowPanelsAvx512Bf16(a, rs, rows, k, dst);
    } else {
      kernels::packColumnPanelsAvx512Bf16(a, cs, rows, k, dst);
    }
    return;
  }
  const Index panels = (rows + kPanelRows - 1) / kPanelRows;
  const Index k2 = (k + 1) / 2;
  for (Index p = 0; p < panels; ++p) {
    std::uint32_t* d = dst + p * k2 * kPanelRows;
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, rows - r0);
    for (Index j = 0; j < k2; ++j) {
      const float* lo = a + r0 * rs + 2 * j * cs;
      const bool has_hi = 2 * j + 1 < k;
      std::uint32_t* out = d + j * kPanelRows;
      for (Index r = 0; r < nr; ++r) {
        const std::uint32_t hi = has_hi ? toBf16Bits(lo[r * rs + cs]) : 0u;
        out[r] = static_cast<std::uint32_t>(toBf16Bits(lo[r * rs])) | (hi << 16);
      }
      for (Index r = nr; r < kPanelRows; ++r)
        out[r] = 0;
    }
  }
}

}  // namespace drift::policy
