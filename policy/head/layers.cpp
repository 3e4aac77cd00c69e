#include "policy/head/layers.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace drift::policy {

namespace {
// Partials on the stack of residualLayerNorm()'s AVX-512 path: one per worker (the pool allows
// 256); more fall back to the Eigen code.
constexpr int kMaxParts = 64;

// Column-wise softmax(scale * s) in place, as torch: exp(scale (s - max)) / sum.
void softmaxCols(MatView s, float scale) noexcept {
  if (activeIsa() >= Isa::kAvx512) {
    kernels::softmaxColsAvx512(s.data(), s.rows(), s.cols(), s.outerStride(), scale);
    return;
  }
  for (Eigen::Index c = 0; c < s.cols(); ++c) {
    auto col = s.col(c).array();
    const float m = col.maxCoeff();
    col = ((col - m) * scale).exp();
    col *= 1.0f / col.sum();
  }
}
}  // namespace

Range splitRange(Eigen::Index n, int index, int count, Eigen::Index align) noexcept {
  const Eigen::Index blocks = (n + align - 1) / align;
  const Eigen::Index per = blocks / count;
  const Eigen::Index extra = blocks % count;
  const Eigen::Index b0 = index * per + std::min<Eigen::Index>(index, extra);
  const Eigen::Index b1 = b0 + per + (index < extra ? 1 : 0);
  return Range{std::min(n, b0 * align), std::min(n, b1 * align)};
}

void layerNormCols(const CMatView& x, const NormWeights& n, float eps, MatView y, int index,
                   int count) noexcept {
  const Range r = splitRange(x.cols(), index, count, 1);
  if (r.size() <= 0) return;
  if (activeIsa() >= Isa::kAvx512) {
    const kernels::ResidualNormArgs a{x.data() + r.begin * x.outerStride(),
                                      nullptr,
                                      x.outerStride(),
                                      nullptr,
                                      0,
                                      0,
                                      nullptr,
                                      n.gamma.data(),
                                      n.beta.data(),
                                      eps,
                                      y.data() + r.begin * y.outerStride(),
                                      y.outerStride(),
                                      x.rows(),
                                      r.size()};
    kernels::residualLayerNormAvx512(a);
    return;
  }
  const auto inv_dim = 1.0f / static_cast<float>(x.rows());
  for (Eigen::Index c = r.begin; c < r.end; ++c) {
    const auto col = x.col(c);
    const float mean = col.sum() * inv_dim;
    // Two-pass variance, as torch does, so that large means do not cancel precision.
    const float var = (col.array() - mean).square().sum() * inv_dim;
    const float inv = 1.0f / std::sqrt(var + eps);
    y.col(c).array() = ((col.array() - mean) * inv) * n.gamma.array() + n.beta.array();
  }
}

void residualLayerNorm(MatView x, const Mat* parts, int n_parts, const Vec& bias,
                       const NormWeights& n, float eps, MatView y) noexcept {
  if (activeIsa() >= Isa::kAvx512 && n_parts <= kMaxParts) {
    // One pass per column for the update and the mean, in L1, instead of four Eigen passes
    // over the whole [d, 1 + H] stream and three more for the LayerNorm.
    const float* ptrs[kMaxParts];
    for (int j = 0; j < n_parts; ++j)
      ptrs[j] = parts[j].data();
    const kernels::ResidualNormArgs a{
        x.data(),    x.data(),       x.outerStride(), ptrs, n_parts,  parts[0].outerStride(),
        bias.data(), n.gamma.data(), n.beta.data(),   eps,  y.data(), y.outerStride(),
        x.rows(),    x.cols()};
    kernels::residualLayerNormAvx512(a);
    return;
  }
  // y is free until the LayerNorm writes it: it holds the sum of the parts.
  y = parts[0];
  for (int j = 1; j < n_parts; ++j)
    y += parts[j];
  x += y;
  x.colwise() += bias;
  layerNormCols(x, n, eps, y, 0, 1);
}

void applyActivation(MatView y, Activation act) noexcept {
  switch (act) {
    case Activation::kNone:
      break;
    case Activation::kRelu:
      y.array() = y.array().max(0.0f);
      break;
    case Activation::kSilu:
      y.array() = y.array() / (1.0f + (-y.array()).exp());
      break;
    case Activation::kGeluTanh: {
      if (activeIsa() >= Isa::kAvx512) {
        kernels::geluTanhAvx512(y.data(), y.rows(), y.cols(), y.outerStride());
        break;
      }
      // 0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3))), torch's approximate="tanh".
      constexpr float kC = 0.7978845608028654f;
      for (Eigen::Index c = 0; c < y.cols(); ++c) {
        auto a = y.col(c).array();
        a = 0.5f * a * (1.0f + (kC * (a + 0.044715f * a * a * a)).tanh());
      }
      break;
    }
  }
}

void LinearWeights::pack(WeightType type) {
  if (!packedGemmEnabled()) {
    if (type == WeightType::kBf16) w = w.unaryExpr([](float v) { return roundToBf16(v); });
    return;
  }
  packed.pack(w, type);
  w = Mat();
}

Range linearRowRange(const LinearWeights& l, int index, int count) noexcept {
  if (l.packed.rows > 0) {
    // Whole panels per worker, so that no two workers write the same output row.
    const Range p = splitRange(l.packed.panels(), index, count, 1);
    return Range{std::min(l.out(), p.begin * kPanelRows), std::min(l.out(), p.end * kPanelRows)};
  }
  return splitRange(l.out(), index, count, 16);
}

void linearRows(const LinearWeights& l, const CMatView& x, MatView y, Activation act,
                bool accumulate, int index, int count, float* scratch) noexcept {
  const Range r = linearRowRange(l, index, count);
  if (r.size() <= 0) return;
  auto out = y.middleRows(r.begin, r.size());
  if (l.packed.rows > 0) {
    packedGemm(l.packed, l.b.data(), x.data(), x.outerStride(), x.cols(), y.data(), y.outerStride(),
               r.begin / kPanelRows, (r.end + kPanelRows - 1) / kPanelRows, 0, l.in(), accumulate,
               scratch);
  } else {
    auto w = l.w.middleRows(r.begin, r.size());
    if (accumulate) {
      out.noalias() += w * x;
    } else {
      out.noalias() = w * x;
    }
    out.colwise() += l.b.segment(r.begin, r.size());
  }
  applyActivation(out, act);
}

void linearBlock(const LinearWeights& l, const CMatView& x, MatView y, Range rows, Range ks,
                 bool with_bias, bool accumulate, Activation act, float* scratch) noexcept {
  if (rows.size() <= 0) return;
  auto out = y.middleRows(rows.begin, rows.size());
  if (l.packed.rows > 0) {
    packedGemm(l.packed, with_bias ? l.b.data() : nullptr, x.data() + ks.begin, x.outerStride(),
               x.cols(), y.data(), y.outerStride(), rows.begin / kPanelRows,
               (rows.end + kPanelRows - 1) / kPanelRows, ks.begin, ks.end, accumulate, scratch);
  } else {
    auto w = l.w.block(rows.begin, ks.begin, rows.size(), ks.size());
    auto xs = x.middleRows(ks.begin, ks.size());
    if (accumulate) {
      out.noalias() += w * xs;
    } else {
      out.noalias() = w * xs;
    }
    if (with_bias) out.colwise() += l.b.segment(rows.begin, rows.size());
  }
  applyActivation(out, act);
}

void attentionHeads(const CMatView& q, const CMatView& k, const CMatView& v, int n_heads,
                    MatView ctx, MatView scores, int index, int count) noexcept {
  attentionHeadRange(q, k, v, n_heads, std::move(ctx), std::move(scores),
                     splitRange(n_heads, index, count, 1));
}

void attentionHeadRange(const CMatView& q, const CMatView& k, const CMatView& v, int n_heads,
                        MatView ctx, MatView scores, Range r) noexcept {
  const Eigen::Index hd = q.rows() / n_heads;
  const Eigen::Index tq = q.cols();
  const Eigen::Index tk = k.cols();
  const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
  auto s = scores.topLeftCorner(tk, tq);
  for (Eigen::Index h = r.begin; h < r.end; ++h) {
    s.noalias() = k.middleRows(h * hd, hd).transpose() * q.middleRows(h * hd, hd);
    softmaxCols(s, scale);
    ctx.middleRows(h * hd, hd).noalias() = v.middleRows(h * hd, hd) * s;
  }
}

void attentionHeadPacked(const float* kt, const float* vp, Eigen::Index tk, Eigen::Index hd,
                         const float* q_h, Eigen::Index ldq, Eigen::Index tq, float* ctx_h,
                         Eigen::Index ldc, MatView scores, float* scratch) noexcept {
  auto s = scores.topLeftCorner(tk, tq);
  const Eigen::Index tk_panels = (tk + kPanelRows - 1) / kPanelRows;
  packedGemmF32(kt, hd * kPanelRows, tk, nullptr, q_h, ldq, hd, tq, s.data(), s.outerStride(), 0,
                tk_panels, false, scratch);
  softmaxCols(s, 1.0f / std::sqrt(static_cast<float>(hd)));
  packedGemmF32(vp, tk * kPanelRows, hd, nullptr, s.data(), s.outerStride(), tk, tq, ctx_h, ldc, 0,
                (hd + kPanelRows - 1) / kPanelRows, false, scratch);
}

void attentionHeadPackedBf16(const std::uint32_t* kt, const std::uint32_t* vp, Eigen::Index tk,
                             Eigen::Index hd, const float* q_h, Eigen::Index ldq, Eigen::Index tq,
                             float* ctx_h, Eigen::Index ldc, MatView scores,
                             float* scratch) noexcept {
  auto s = scores.topLeftCorner(tk, tq);
  auto* xp = reinterpret_cast<const std::uint32_t*>(scratch);
  const Eigen::Index hd2 = (hd + 1) / 2, tk2 = (tk + 1) / 2;
  packTokens(true, q_h, ldq, hd, tq, scratch);
  packedGemmBf16(kt, hd2 * kPanelRows, tk, nullptr, xp, hd2, tq, s.data(), s.outerStride(), 0,
                 (tk + kPanelRows - 1) / kPanelRows, false);
  softmaxCols(s, 1.0f / std::sqrt(static_cast<float>(hd)));
  packTokens(true, s.data(), s.outerStride(), tk, tq, scratch);
  packedGemmBf16(vp, tk2 * kPanelRows, hd, nullptr, xp, tk2, tq, ctx_h, ldc, 0,
                 (hd + kPanelRows - 1) / kPanelRows, false);
}

void sinusoidalTime(float t, Eigen::Ref<Vec> out) noexcept {
  const Eigen::Index half = out.size() / 2;
  for (Eigen::Index i = 0; i < half; ++i) {
    const float f =
        std::exp(-std::log(10000.0f) * static_cast<float>(i) / static_cast<float>(half));
    out[i] = std::sin(t * f);
    out[half + i] = std::cos(t * f);
  }
}

}  // namespace drift::policy
