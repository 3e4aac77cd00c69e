// The DrifOv forward pass on preallocated buffers (see head_impl.hpp for the layout).
#include <algorithm>
#include <cmath>
#include <numeric>

#include "policy/head/head_impl.hpp"

namespace drift::policy {

namespace {
using Index = Eigen::Index;
}  // namespace

void DrifOvHead::Impl::prepare(int max_vl_tokens) {
  const Index d = cfg.d_model, H = cfg.horizon, T = cfg.tokens();
  const Index S = max_vl_tokens, A = cfg.max_action_dim;

  if (dims.dtype == WeightType::kBf16) {
    // The action encoder is evaluated here, in FP32, on the bf16-rounded weights that a bf16
    // head stands for.
    for (LinearWeights* l : {&w.action1, &w.action2, &w.action3})
      l->w = l->w.unaryExpr([](float v) { return roundToBf16(v); });
  }
  // Zero action seed and t = 0 (seed eq. one_step_inference) make the action encoder's
  // output one constant vector, identical for every position: compute it once here.
  Vec a0 = Vec::Zero(A);
  Vec h1 = w.action1.w * a0 + w.action1.b;
  Vec cat(2 * d);
  cat.head(d) = h1;
  sinusoidalTime(0.0f, cat.tail(d));
  Vec h2 = w.action2.w * cat + w.action2.b;
  h2.array() = h2.array() / (1.0f + (-h2.array()).exp());  // swish
  Vec a_enc = w.action3.w * h2 + w.action3.b;
  base_query = w.pos_emb;
  base_query.colwise() += a_enc;
  // After the last direct use of the unpacked matrices above.
  const Index scratch_floats = packHeadWeights(w, T, S, dims.dtype);
  // Only needed above: not resident.
  for (LinearWeights* l : {&w.action1, &w.action2, &w.action3})
    *l = LinearWeights();
  dims.weight_bytes = headWeightBytes(w);
  dims.bf16_dot = dims.dtype == WeightType::kBf16 && bf16DotEnabled();

  vl_packed.setZero(cfg.vl_dim, S);
  mem.setZero(d, S);
  const auto workers = static_cast<std::size_t>(pool->size());
  const Index hd = cfg.headDim();
  const auto pad = [](Index n) { return (n + kPanelRows - 1) / kPanelRows * kPanelRows; };
  packed_attention = packedGemmEnabled() && d % kPanelRows == 0;
  bf16_attention = packed_attention && dims.bf16_dot && hd % 2 == 0;
  kv.clear();
  kv_packed.clear();
  kv_pairs.clear();
  kv_stage.clear();
  self_packed.clear();
  self_pairs.clear();
  if (packed_attention) {
    const auto half = [](Index n) { return (n + 1) / 2; };
    kt_size = bf16_attention ? pad(S) * half(hd) : pad(S) * hd;
    v_size = bf16_attention ? pad(hd) * half(S) : pad(hd) * S;
    const auto kv_n = static_cast<std::size_t>(cfg.n_heads * (kt_size + v_size));
    // K^T then V of one head over 1 + H tokens.
    const auto self_n = static_cast<std::size_t>(
        bf16_attention ? pad(T) * half(hd) + pad(hd) * half(T) : pad(T) * hd + pad(hd) * T);
    for (int b = 0; b < cfg.n_blocks; ++b) {
      if (bf16_attention) {
        kv_pairs.push_back(alignedPairZeros(kv_n));
      } else {
        kv_packed.push_back(alignedFloatZeros(kv_n));
      }
    }
    kv_stage.assign(workers, Mat::Zero(2 * d, S));
    for (std::size_t i = 0; i < workers; ++i) {
      if (bf16_attention) {
        self_pairs.push_back(alignedPairZeros(self_n));
      } else {
        self_packed.push_back(alignedFloatZeros(self_n));
      }
    }
  } else {
    kv.assign(static_cast<std::size_t>(cfg.n_blocks), Mat::Zero(2 * d, S));
  }
  state_n.setZero(cfg.max_state_dim);
  state_h.setZero(cfg.state_hidden);
  prefix_in.setZero(A, H);
  mask_in.setZero(A, H);
  prefix_h.setZero(d, H);
  x.setZero(d, T);
  qkv.setZero(3 * d, T);
  q.setZero(d, T);
  hid.setZero(cfg.ffn_dim, T);
  dec_h.setZero(cfg.decoder_hidden, H);
  out_n.setZero(A, H);
  scores.assign(workers, Mat::Zero(std::max(S, T), T));
  x_worker.assign(workers, Mat::Zero(d, T));
  for (auto& p : partial)
    p.assign(workers, Mat::Zero(d, T));
  xn_worker.assign(workers, Mat::Zero(d, T));
  ctx_worker.assign(static_cast<std::size_t>(pool->size()), Mat::Zero(d, T));
  // Packed attention multiplies depth hd and depth nb <= S_max products of 1 + H columns.
  const Index attn_floats = packed_attention ? packedScratchSize(std::max({S, T, hd}), T) : 0;
  gemm_scratch.assign(workers, Vec::Zero(std::max<Index>({1, scratch_floats, attn_floats})));
  cache_valid = false;
}

void DrifOvHead::Impl::gatherFeatures(const HeadRequest& r) noexcept {
  // allocation-free: runs once per feature frame, not per request.
  const auto vl_dim = static_cast<std::size_t>(cfg.vl_dim);
  const std::size_t s = r.vl_tokens.size() / vl_dim;
  // Pack valid tokens, image first then text, so that each block attends a contiguous
  // column range and padding never enters the softmax.
  Index col = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const bool want_image = pass == 0;
    for (std::size_t i = 0; i < s; ++i) {
      if (r.token_valid[i] == 0 || (r.is_image[i] != 0) != want_image) continue;
      std::copy_n(r.vl_tokens.data() + i * vl_dim, vl_dim, vl_packed.col(col).data());
      ++col;
    }
    (want_image ? n_img : n_txt) = col - (want_image ? 0 : n_img);
  }
  cache_seq = r.feature_seq;
  cache_valid = true;
}

void DrifOvHead::Impl::featureCache(int i, int c) noexcept {
  // allocation-free: runs once per feature frame, not per request.
  const Index n = n_img + n_txt;
  if (n <= 0) return;
  // In place: the packed tokens are not read again before the next feature frame.
  layerNormCols(vl_packed.leftCols(n), w.vl_norm, cfg.ln_eps, vl_packed.leftCols(n), i, c);
  pool->barrier();
  linearRows(w.vl_proj, vl_packed.leftCols(n), mem.leftCols(n), Activation::kNone, false, i, c,
             scratch(i));
  pool->barrier();
  if (packed_attention) {
    const Index d = cfg.d_model, hd = cfg.headDim();
    const Range heads = headRange(i, c);
    if (heads.size() <= 0) return;
    Mat& st = kv_stage[static_cast<std::size_t>(i)];
    const Range krows{heads.begin * hd, heads.end * hd};
    const Range vrows{d + krows.begin, d + krows.end};
    // Even blocks multiply the image memory, odd blocks the text memory: the image blocks
    // first, then the text blocks, so that each memory's tokens are packed once for all
    // its blocks (not twice per block, once for K and once for V).
    for (int pass = 0; pass < 2; ++pass) {
      const bool image = pass == 0;
      const Index c0 = image ? 0 : n_img;
      const Index nb = image ? n_img : n_txt;
      if (nb == 0 || cfg.n_blocks <= pass) continue;
      const PackedMatrix& first = w.blocks[static_cast<std::size_t>(pass)].cross_kv.packed;
      float* xp = scratch(i);
      packTokens(first.bf16, mem.data() + c0 * mem.outerStride(), mem.outerStride(), d, nb, xp);
      for (int b = pass; b < cfg.n_blocks; b += 2) {
        const LinearWeights& l = w.blocks[static_cast<std::size_t>(b)].cross_kv;
        for (const Range rows : {krows, vrows}) {
          packedGemmOnPacked(l.packed, l.b.data(), xp, nb, st.data(), st.outerStride(),
                             rows.begin / kPanelRows, (rows.end + kPanelRows - 1) / kPanelRows, 0,
                             d, false);
        }
        const auto ub = static_cast<std::size_t>(b);
        for (Index h = heads.begin; h < heads.end; ++h) {
          const float* k_h = st.data() + h * hd;
          const float* v_h = st.data() + d + h * hd;
          const Index ld = st.outerStride();
          if (bf16_attention) {
            std::uint32_t* base = kv_pairs[ub].get() + h * (kt_size + v_size);
            packPanelsBf16(k_h, ld, 1, nb, hd, base);
            packPanelsBf16(v_h, 1, ld, hd, nb, base + kt_size);
          } else {
            float* base = kv_packed[ub].get() + h * (kt_size + v_size);
            packPanels(k_h, ld, 1, nb, hd, base);
            packPanels(v_h, 1, ld, hd, nb, base + kt_size);
          }
        }
      }
    }
    return;
  }
  for (int b = 0; b < cfg.n_blocks; ++b) {
    const bool image = b % 2 == 0;  // block 0 attends image tokens, block 1 text, ...
    const Index c0 = image ? 0 : n_img;
    const Index nb = image ? n_img : n_txt;
    if (nb == 0) continue;
    linearRows(w.blocks[static_cast<std::size_t>(b)].cross_kv, mem.middleCols(c0, nb),
               kv[static_cast<std::size_t>(b)].leftCols(nb), Activation::kNone, false, i, c,
               scratch(i));
  }
}

void DrifOvHead::Impl::prepareTokens(const HeadRequest& r) noexcept {
  // allocation-free
  const auto ad = static_cast<std::size_t>(dims.action_dim);
  const auto L = static_cast<std::size_t>(r.prefix_len);
  stats.state.normalizePadded(r.state, {state_n.data(), static_cast<std::size_t>(state_n.size())});

  // m_{h,j} = I[h < L] nu_{h,j} (seed eq. mask); the encoder sees m * normalized prefix.
  prefix_in.setZero();
  mask_in.setZero();
  for (std::size_t h = 0; h < L; ++h) {
    for (std::size_t j = 0; j < ad; ++j) {
      const std::size_t k = h * ad + j;
      if (!r.prefix_mask.empty() && r.prefix_mask[k] == 0) continue;
      const auto hi = static_cast<Index>(h), ji = static_cast<Index>(j);
      mask_in(ji, hi) = 1.0f;
      prefix_in(ji, hi) = stats.action.normalizeOne(j, r.prefix[k]);
    }
  }
}

void DrifOvHead::Impl::encodeTokens(const HeadRequest& r, int i, int c) noexcept {
  // allocation-free
  const Index H = cfg.horizon;
  auto queries = x.rightCols(H);
  const bool cond = cfg.prefix_conditioning;
  // Stage 1: hidden layers of the state encoder and the prefix encoder.
  linearRows(w.state1, state_n, state_h, Activation::kRelu, false, i, c, scratch(i));
  if (cond) linearRows(w.prefix1, prefix_in, prefix_h, Activation::kSilu, false, i, c, scratch(i));
  pool->barrier();
  // Stage 2: the state token and the action queries, each worker on its rows of d.
  {
    linearRows(w.state2, state_h, x.col(0), Activation::kNone, false, i, c, scratch(i));
    // The rows this worker's prefix2/prefix_mask products wrote (same split for both).
    const Range rr = cond ? linearRowRange(w.prefix2, i, c) : splitRange(cfg.d_model, i, c, 16);
    auto rows = queries.middleRows(rr.begin, rr.size());
    if (cond) {
      linearRows(w.prefix2, prefix_h, queries, Activation::kNone, false, i, c, scratch(i));
      linearRows(w.prefix_mask, mask_in, queries, Activation::kNone, true, i, c, scratch(i));
      // Two broadcasts, not one of a sum: Replicate of an expression evaluates it into a
      // heap temporary.
      rows.colwise() += w.overlap_emb.col(r.prefix_len).segment(rr.begin, rr.size());
      rows.colwise() += w.offset_emb.col(r.offset).segment(rr.begin, rr.size());
      rows += base_query.middleRows(rr.begin, rr.size());
    } else {
      rows = base_query.middleRows(rr.begin, rr.size());
    }
  }
}

Range DrifOvHead::Impl::headRange(int index, int count) const noexcept {
  const Index group = kPanelRows / std::gcd<Index>(cfg.headDim(), kPanelRows);
  const Range groups = splitRange((cfg.n_heads + group - 1) / group, index, count, 1);
  return Range{std::min<Index>(cfg.n_heads, groups.begin * group),
               std::min<Index>(cfg.n_heads, groups.end * group)};
}

void DrifOvHead::Impl::reducePartials(int index, int count, int parity, const Vec& bias) noexcept {
  // allocation-free. Every worker adds the same values in the same order (partial 0, 1, ..,
  // then the bias), so all residual copies stay bit-identical.
  Mat& xi = x_worker[static_cast<std::size_t>(index)];
  Mat& sum = xn_worker[static_cast<std::size_t>(index)];  // free until the next LayerNorm
  const auto& p = partial[parity];
  sum = p[0];
  for (int j = 1; j < count; ++j)
    sum += p[static_cast<std::size_t>(j)];
  xi += sum;
  xi.colwise() += bias;
}

void DrifOvHead::Impl::runBlocks(int i, int c) noexcept {
  // allocation-free. All blocks in one dispatch, split the tensor-parallel way so that a
  // block needs 3 barriers instead of 6 dispatches: worker i owns whole heads (its rows of
  // Q, K, V, its attention heads) and a slice of the FFN's hidden units, and multiplies its
  // slice of the next projection's K (the output projection's columns of its heads, fc2's
  // columns of its hidden units) into its own partial. After the barrier every worker adds
  // all partials to its own copy of x and normalizes that copy itself (LayerNorm is cheap
  // next to a barrier on a shared machine). Attention is no longer computed twice.
  //
  // Partials alternate between two buffers: a worker writes partial[p][i] only in the step
  // after the barrier that ended the last reads of partial[p] (the reduction before it).
  const auto ui = static_cast<std::size_t>(i);
  const Index d = cfg.d_model, hd = cfg.headDim();
  const float eps = cfg.ln_eps;
  Mat& xi = x_worker[ui];
  Mat& xn_i = xn_worker[ui];
  Mat& ctx = ctx_worker[ui];
  Mat& sc = scores[ui];
  float* scr = scratch(i);
  xi = x;
  const Range heads = headRange(i, c);
  const Range hrows{heads.begin * hd, heads.end * hd};
  const Range all_d{0, d};
  const Range frows = splitRange(cfg.ffn_dim, i, c, kPanelRows);
  int par = 0;
  // y = this worker's partial of the projection `l` over its K-slice `ks` of `in`; after the
  // barrier, x += all partials + bias and xn_i = next(x) (no LayerNorm when next is null).
  const auto project = [&](const LinearWeights& l, const Mat& in, Range ks,
                           const NormWeights* next) noexcept {
    Mat& p = partial[par][ui];
    if (ks.size() > 0) {
      linearBlock(l, in, p, all_d, ks, false, false, Activation::kNone, scr);
    } else {
      p.setZero();  // more workers than head groups: this one contributes nothing
    }
    pool->barrier();
    if (next != nullptr) {
      residualLayerNorm(xi, partial[par].data(), c, l.b, *next, eps, xn_i);
    } else {
      reducePartials(i, c, par, l.b);
    }
    par ^= 1;
  };
  if (cfg.n_blocks > 0) layerNormCols(xi, w.blocks[0].norm1, eps, xn_i, 0, 1);
  for (int b = 0; b < cfg.n_blocks; ++b) {
    const BlockWeights& bw = w.blocks[static_cast<std::size_t>(b)];
    // xn_i = norm1(x): the previous block's last projection (or the line above) computed it.
    if (bw.self_q.packed.rows > 0 && hrows.size() > 0) {
      // Q, K and V multiply the same tokens: pack them once for the three.
      packTokens(bw.self_q.packed.bf16, xn_i.data(), xn_i.outerStride(), d, xn_i.cols(), scr);
      const Index pb = hrows.begin / kPanelRows, pe = (hrows.end + kPanelRows - 1) / kPanelRows;
      Index row = 0;
      for (const LinearWeights* l : {&bw.self_q, &bw.self_k, &bw.self_v}) {
        packedGemmOnPacked(l->packed, l->b.data(), scr, xn_i.cols(), qkv.data() + row,
                           qkv.outerStride(), pb, pe, 0, d, false);
        row += d;
      }
    } else {
      linearBlock(bw.self_q, xn_i, qkv.topRows(d), hrows, all_d, true, false, Activation::kNone,
                  scr);
      linearBlock(bw.self_k, xn_i, qkv.middleRows(d, d), hrows, all_d, true, false,
                  Activation::kNone, scr);
      linearBlock(bw.self_v, xn_i, qkv.bottomRows(d), hrows, all_d, true, false, Activation::kNone,
                  scr);
    }
    if (packed_attention) {
      const Index T = qkv.cols(), ld = qkv.outerStride();
      const Index t_pad = (T + kPanelRows - 1) / kPanelRows * kPanelRows;
      for (Index h = heads.begin; h < heads.end; ++h) {
        const float* k_h = qkv.data() + d + h * hd;
        const float* v_h = qkv.data() + 2 * d + h * hd;
        if (bf16_attention) {
          std::uint32_t* kt = self_pairs[ui].get();
          std::uint32_t* vp = kt + t_pad * ((hd + 1) / 2);
          packPanelsBf16(k_h, ld, 1, T, hd, kt);
          packPanelsBf16(v_h, 1, ld, hd, T, vp);
          attentionHeadPackedBf16(kt, vp, T, hd, qkv.data() + h * hd, ld, T, ctx.data() + h * hd,
                                  ctx.outerStride(), sc, scr);
        } else {
          float* kt = self_packed[ui].get();
          float* vp = kt + t_pad * hd;
          packPanels(k_h, ld, 1, T, hd, kt);
          packPanels(v_h, 1, ld, hd, T, vp);
          attentionHeadPacked(kt, vp, T, hd, qkv.data() + h * hd, ld, T, ctx.data() + h * hd,
                              ctx.outerStride(), sc, scr);
        }
      }
    } else {
      attentionHeadRange(qkv.topRows(d), qkv.middleRows(d, d), qkv.bottomRows(d), cfg.n_heads, ctx,
                         sc, heads);
    }
    const Index nb = b % 2 == 0 ? n_img : n_txt;  // kv[b] holds this block's memory columns
    project(bw.self_out, ctx, hrows, nb > 0 ? &bw.norm2 : nullptr);

    if (nb > 0) {
      linearBlock(bw.cross_q, xn_i, q, hrows, all_d, true, false, Activation::kNone, scr);
      if (packed_attention) {
        const auto ub = static_cast<std::size_t>(b);
        for (Index h = heads.begin; h < heads.end; ++h) {
          const float* q_h = q.data() + h * hd;
          float* c_h = ctx.data() + h * hd;
          if (bf16_attention) {
            const std::uint32_t* base = kv_pairs[ub].get() + h * (kt_size + v_size);
            attentionHeadPackedBf16(base, base + kt_size, nb, hd, q_h, q.outerStride(), q.cols(),
                                    c_h, ctx.outerStride(), sc, scr);
          } else {
            const float* base = kv_packed[ub].get() + h * (kt_size + v_size);
            attentionHeadPacked(base, base + kt_size, nb, hd, q_h, q.outerStride(), q.cols(), c_h,
                                ctx.outerStride(), sc, scr);
          }
        }
      } else {
        const Mat& kvb = kv[static_cast<std::size_t>(b)];
        attentionHeadRange(q, kvb.topLeftCorner(d, nb), kvb.bottomLeftCorner(d, nb), cfg.n_heads,
                           ctx, sc, heads);
      }
      project(bw.cross_out, ctx, hrows, &bw.norm3);
    } else {
      // No memory token of this kind: attention contributes zeros, so only the output
      // projection's bias remains (the reference does the same).
      xi.colwise() += bw.cross_out.b;
      layerNormCols(xi, bw.norm3, eps, xn_i, 0, 1);
    }

    linearBlock(bw.ffn1, xn_i, hid, frows, all_d, true, false, Activation::kGeluTanh, scr);
    // The next block's norm1, after the last block the decoder's final_norm.
    project(
        bw.ffn2, hid, frows,
        b + 1 < cfg.n_blocks ? &w.blocks[static_cast<std::size_t>(b) + 1].norm1 : &w.final_norm);
  }
  if (cfg.n_blocks == 0) layerNormCols(xi, w.final_norm, eps, xn_i, 0, 1);
}

void DrifOvHead::Impl::decode(int i, int c) noexcept {
  // allocation-free. runBlocks left final_norm(x) in every worker's own xn copy (all equal),
  // so the first decoder layer needs no barrier.
  const Index H = cfg.horizon;
  linearRows(w.dec1, xn_worker[static_cast<std::size_t>(i)].rightCols(H), dec_h, Activation::kRelu,
             false, i, c, scratch(i));
  pool->barrier();
  linearRows(w.dec2, dec_h, out_n, Activation::kNone, false, i, c, scratch(i));
}

void DrifOvHead::Impl::writeOutput(const HeadRequest& r, std::span<float> out) noexcept {
  // allocation-free
  const Index H = cfg.horizon;
  const auto ad = static_cast<std::size_t>(dims.action_dim);
  const auto L = static_cast<std::size_t>(r.prefix_len);
  for (std::size_t h = 0; h < static_cast<std::size_t>(H); ++h) {
    stats.action.unnormalize({out_n.col(static_cast<Index>(h)).data(), ad},
                             out.subspan(h * ad, ad));
  }
  // Hard prefix copy (seed eq. hard_prefix_copy) in physical units: a select, not
  // m*p + (1-m)*A, so committed values are the caller's bits exactly.
  for (std::size_t k = 0; k < L * ad; ++k) {
    if (r.prefix_mask.empty() || r.prefix_mask[k] != 0) out[k] = r.prefix[k];
  }
}

void DrifOvHead::Impl::forward(const HeadRequest& r, std::span<float> out) noexcept {
  // allocation-free. The serial steps (gathering the valid tokens, normalizing the state and
  // prefix) run on the calling thread; everything else is one dispatch with barriers between
  // dependent steps, so a call costs one wake-up of the caller instead of one per step.
  const bool new_frame = !cache_valid || r.feature_seq != cache_seq;
  if (new_frame) {
    gatherFeatures(r);
    ++cache_misses;
  } else {
    ++cache_hits;
  }
  prepareTokens(r);
  auto pass = [&](int i, int c) noexcept {
    // featureCache's last step (the memory K/V) feeds only the blocks; the barrier inside
    // encodeTokens orders it before them.
    if (new_frame) featureCache(i, c);
    encodeTokens(r, i, c);
    pool->barrier();
    runBlocks(i, c);
    decode(i, c);
  };
  pool->forEach(pass);
  writeOutput(r, out);
}

}  // namespace drift::policy
