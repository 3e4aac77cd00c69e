#include "policy/head/packed_gemm.hpp"

#include <algorithm>
#include <new>

namespace drift::policy {

using Index = Eigen::Index;

void AlignedFree::operator()(float* p) const noexcept {
  ::operator delete[](p, std::align_val_t{64});
}

void PackedMatrix::pack(const Eigen::MatrixXf& w) {
  rows = w.rows();
  cols = w.cols();
  const auto size = static_cast<std::size_t>(panels() * cols * kPanelRows);
  data.reset(static_cast<float*>(::operator new[](size * sizeof(float), std::align_val_t{64})));
  std::fill_n(data.get(), size, 0.0f);
  for (Index p = 0; p < panels(); ++p) {
    float* dst = data.get() + p * cols * kPanelRows;
    const Index r0 = p * kPanelRows;
    const Index nr = std::min(kPanelRows, rows - r0);
    for (Index k = 0; k < cols; ++k) {
      for (Index r = 0; r < nr; ++r)
        dst[k * kPanelRows + r] = w(r0 + r, k);
    }
  }
}

void packedGemm(const PackedMatrix& w, const float* bias, const float* x, Index ldx, Index n,
                float* y, Index ldy, Index panel_begin, Index panel_end, bool accumulate,
                float* scratch) noexcept {
  const Index K = w.cols;
  const Index tiles = (n + kTileTokens - 1) / kTileTokens;
  // Pack the token columns: scratch[tile][k][14], padding tokens zero.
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
  const kernels::PanelArgs a{w.data.get(), K,           w.rows,    bias,      scratch, n, y,
                             ldy,          panel_begin, panel_end, accumulate};
  // activeIsa() is decided once at load (pack() asked first), so this reads a constant.
  if (activeIsa() == Isa::kAvx512) {
    kernels::panelsAvx512(a);
  } else {
    kernels::panelsAvx2(a);
  }
}

}  // namespace drift::policy
