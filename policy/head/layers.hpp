#pragma once
// Eigen building blocks of the head. Activations are column-major [features, tokens]: one
// token per contiguous column, so LayerNorm and softmax run over contiguous memory and a
// linear layer is one GEMM Y = W X with W stored [out, in].
//
// Every function here is noexcept and allocation-free given preallocated outputs (Eigen's
// GEMM packs its blocks on the stack; see EIGEN_STACK_ALLOCATION_LIMIT in CMakeLists.txt).
// Parallel variants take a worker (index, count) and touch only that worker's slice.

#include <Eigen/Core>

#include "policy/head/packed_gemm.hpp"

namespace drift::policy {

using Mat = Eigen::MatrixXf;
using Vec = Eigen::VectorXf;
using MatView = Eigen::Ref<Mat, 0, Eigen::OuterStride<>>;
using CMatView = Eigen::Ref<const Mat, 0, Eigen::OuterStride<>>;

struct LinearWeights {
  Mat w;                // [out, in] as loaded; released by pack()
  Vec b;                // [out]
  PackedMatrix packed;  // the layout linearRows() multiplies with, once packed
  Eigen::Index in() const { return packed.rows > 0 ? packed.cols : w.cols(); }
  Eigen::Index out() const { return packed.rows > 0 ? packed.rows : w.rows(); }
  // Packs w for packedGemm() and frees it (the weights are not kept twice). On the
  // baseline ISA path nothing is packed: kBf16 then only rounds w to bf16 values. Setup only.
  void pack(WeightType type = WeightType::kF32);
};

struct NormWeights {
  Vec gamma;
  Vec beta;
};

enum class Activation { kNone, kRelu, kSilu, kGeluTanh };

// [begin, end) of `n` items for worker `index` of `count`; slices are multiples of `align`
// (SIMD-friendly row blocks) except the last.
struct Range {
  Eigen::Index begin;
  Eigen::Index end;
  Eigen::Index size() const { return end - begin; }
};
Range splitRange(Eigen::Index n, int index, int count, Eigen::Index align) noexcept;

// y[:, c] = LayerNorm(x[:, c]) for the columns of this worker's slice; y may be x (in
// place). RT-safe.
void layerNormCols(const CMatView& x, const NormWeights& n, float eps, MatView y, int index,
                   int count) noexcept;

// The residual update after a K-split projection, then the next LayerNorm, over all columns:
// x += (parts[0] + ... + parts[n_parts - 1]) + bias, y = LayerNorm(x). Every caller that
// passes the same operands gets bit-identical x and y (the workers' residual copies stay
// equal). y must not alias x or a part. RT-safe.
void residualLayerNorm(MatView x, const Mat* parts, int n_parts, const Vec& bias,
                       const NormWeights& n, float eps, MatView y) noexcept;

// The output rows that worker `index` of `count` computes in linearRows(l, ...); code that
// post-processes a layer's output inside the same dispatch must use the same rows.
Range linearRowRange(const LinearWeights& l, int index, int count) noexcept;

// Rows of this worker's slice of y = act(W x + b), or y += W x + b when accumulate is true
// (a residual add, act must be kNone). A packed layer needs `scratch`, this worker's
// 64-byte aligned buffer of packedScratchSize(in, x.cols()) floats. RT-safe.
void linearRows(const LinearWeights& l, const CMatView& x, MatView y, Activation act,
                bool accumulate, int index, int count, float* scratch) noexcept;

// y rows [rows.begin, rows.end) (+)= W[rows, ks] x[ks, :] (+ b[rows] when with_bias), then
// act on those rows (act must be kNone when accumulating). rows.begin is a multiple of
// kPanelRows (whole panels per caller, so that no two workers write one output row); on bf16
// weights ks.begin is even. x and y are the full operands. RT-safe.
void linearBlock(const LinearWeights& l, const CMatView& x, MatView y, Range rows, Range ks,
                 bool with_bias, bool accumulate, Activation act, float* scratch) noexcept;

// Multi-head attention for this worker's heads: ctx rows of head h = V_h softmax(K_h^T Q_h /
// sqrt(hd)). q [d, Tq], k and v [d, Tk] with Tk >= 1; scores is per-worker scratch with at
// least Tk rows and Tq columns. RT-safe.
void attentionHeads(const CMatView& q, const CMatView& k, const CMatView& v, int n_heads,
                    MatView ctx, MatView scores, int index, int count) noexcept;
// The same for heads [heads.begin, heads.end) only.
void attentionHeadRange(const CMatView& q, const CMatView& k, const CMatView& v, int n_heads,
                        MatView ctx, MatView scores, Range heads) noexcept;

// One head of attention on packed operands (packed_gemm.hpp, packedGemmEnabled() only):
// ctx_h [hd, tq] = V_h softmax(K_h^T Q_h / sqrt(hd)), with kt = K_h^T packed as
// packPanels(rows tk, k hd) and vp = V_h packed as packPanels(rows hd, k tk); q_h [hd, tq]
// with leading dimension ldq, ctx_h with ldc; scores as for attentionHeads(); scratch as
// for packedGemm() with depth max(hd, tk). RT-safe.
void attentionHeadPacked(const float* kt, const float* vp, Eigen::Index tk, Eigen::Index hd,
                         const float* q_h, Eigen::Index ldq, Eigen::Index tq, float* ctx_h,
                         Eigen::Index ldc, MatView scores, float* scratch) noexcept;

// The same with bf16 operands for the VDPBF16PS kernel (bf16DotEnabled() only): kt = K_h^T
// packed as packPanelsBf16(rows tk, k hd), vp = V_h as packPanelsBf16(rows hd, k tk); Q_h and
// the softmax probabilities are rounded to bf16 when packed, scores, softmax and
// accumulation stay FP32. RT-safe.
void attentionHeadPackedBf16(const std::uint32_t* kt, const std::uint32_t* vp, Eigen::Index tk,
                             Eigen::Index hd, const float* q_h, Eigen::Index ldq, Eigen::Index tq,
                             float* ctx_h, Eigen::Index ldc, MatView scores,
                             float* scratch) noexcept;

// In-place activation of a block. RT-safe.
void applyActivation(MatView y, Activation act) noexcept;

// Sinusoidal time encoding tau(t) = [sin(t f_i) || cos(t f_i)], f_i = 10000^(-i / (w/2)).
void sinusoidalTime(float t, Eigen::Ref<Vec> out) noexcept;

}  // namespace drift::policy
