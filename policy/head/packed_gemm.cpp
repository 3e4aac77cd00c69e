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
void packTokens(const float* x, Index ldx, Index K, Index n, float* scratch) noexcept {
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

// scratch[tile][k / 2][14] = the bf16 pair (x(k, t), x(k + 1, t)) rounded to nearest even,
// a zero pad past an odd K and for padding tokens.
void packTokensBf16(const float* x, Index ldx, Index K, Index n, std::uint32_t* scratch) noexcept {
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
  const Index K2 = (K + 1) / 2;
  for (Index tile = 0; tile < tiles; ++tile) {
    std::uint32_t* dst = scratch + tile * K2 * kTileTokens;
    const Index t0 = tile * kTileTokens;
    const Index nt = std::min(kTileTokens, n - t0);
    for (Index t = 0; t < kTileTokens; ++t) {
      if (t >= nt) {
        for (Index k = 0; k < K2; ++k)
          dst[k * kTileTokens + t] = 0;
        continue;
      }
      const float* src = x + (t0 + t) * ldx;
      for (Index k = 0; k + 1 < K; k += 2) {
        dst[(k / 2) * kTileTokens + t] = static_cast<std::uint32_t>(toBf16Bits(src[k])) |
                                         (static_cast<std::uint32_t>(toBf16Bits(src[k + 1])) << 16);
      }
      if ((K & 1) != 0) dst[(K / 2) * kTileTokens + t] = toBf16Bits(src[K - 1]);
    }
  }
}

}  // namespace

void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Index ldx, Index n,
                float* y, Index ldy, Index panel_begin, Index panel_end, Index k_begin, Index k_end,
                bool accumulate, float* scratch) noexcept {
  const Index K = k_end - k_begin;
  if (w.bf16) {
    // Pairs of this range; an odd range can only be the tail of an odd K (k_begin even).
    auto* xp = reinterpret_cast<std::uint32_t*>(scratch);
    packTokensBf16(x, ldx, K, n, xp);
    const Index k2 = w.pairCols();
    const kernels::PanelArgsBf16 a{w.pairs.get() + (k_begin / 2) * kPanelRows,
                                   k2 * kPanelRows,
                                   (K + 1) / 2,
                                   w.rows,
                                   bias,
                                   xp,
                                   n,
                                   y,
                                   ldy,
                                   panel_begin,
                                   panel_end,
                                   accumulate};
    kernels::panelsAvx512Bf16(a);
    return;
  }
  packedGemmF32(w.data.get() + k_begin * kPanelRows, w.cols * kPanelRows, w.rows, bias, x, ldx, K,
                n, y, ldy, panel_begin, panel_end, accumulate, scratch);
}

void packedGemmF32(const float* wp, Index panel_stride, Index rows, const float* bias,
                   const float* x, Index ldx, Index k, Index n, float* y, Index ldy,
                   Index panel_begin, Index panel_end, bool accumulate, float* scratch) noexcept {
  packTokens(x, ldx, k, n, scratch);
  const kernels::PanelArgs a{wp, panel_stride, k,           rows,      bias,      scratch, n,
                             y,  ldy,          panel_begin, panel_end, accumulate};
  // activeIsa() is decided once at load (pack() asked first), so this reads a constant.
  if (activeIsa() >= Isa::kAvx512) {
    kernels::panelsAvx512(a);
  } else {
    kernels::panelsAvx2(a);
  }
}

void packPanels(const float* a, Index rs, Index cs, Index rows, Index k, float* dst) noexcept {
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

}  // namespace drift::policy
