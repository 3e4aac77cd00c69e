// The encoder's image path on preallocated buffers (see encoder_impl.hpp for the layout).
#include <algorithm>

#include "vision/encoder/encoder_config.hpp"
#include "vision/encoder/encoder_impl.hpp"

namespace drift::vision {

namespace {
using Index = Eigen::Index;

// torch.nn.functional.adaptive_avg_pool2d's bins: [floor(i n / k), ceil((i + 1) n / k)).
Index binBegin(Index i, Index n, Index k) {
  return (i * n) / k;
}
Index binEnd(Index i, Index n, Index k) {
  return ((i + 1) * n + k - 1) / k;
}
}  // namespace

void VisionEncoder::Impl::prepare() {
  const Index d = dims.d_model, C = max_cameras, p = dims.patch;
  grid = encoderGrid(dims);
  P = grid * grid;
  pool_side = encoderPoolSide(dims);
  K = dims.image_tokens;
  base.assign(static_cast<std::size_t>(C), Mat());
  for (Index c = 0; c < C; ++c) {
    Mat& b = base[static_cast<std::size_t>(c)];
    b = w.pos_emb;
    b.colwise() += w.cam_emb.col(c);
  }
  Index max_in = 0;
  const auto pack = [&](LinearWeights& l) {
    max_in = std::max(max_in, l.in());
    l.pack();
  };
  pack(w.patch_embed);
  for (EncoderBlockWeights& b : w.blocks) {
    for (LinearWeights* l : {&b.qkv, &b.out, &b.fc1, &b.fc2})
      pack(*l);
  }
  pack(w.proj);

  const Index T = C * P;
  patches.setZero(3 * p * p, T);
  x.setZero(d, T);
  xn.setZero(d, T);
  qkv.setZero(3 * d, T);
  ctx.setZero(d, T);
  hid.setZero(dims.ffn_dim, T);
  pooled.setZero(d, C * K);
  out.setZero(dims.vl_dim, C * K);
  const auto workers = static_cast<std::size_t>(pool->size());
  scores.assign(workers, Mat::Zero(P, P));
  gemm_scratch.assign(workers, Vec::Zero(std::max<Index>(1, packedScratchSize(max_in, T))));
}

void VisionEncoder::Impl::forwardImages(std::span<const std::span<const float>> images,
                                        std::span<float> tokens) noexcept {
  // allocation-free
  if (pool->size() > 1) {
    runImages(images, tokens);
    return;
  }
  // One worker: the whole pass is one dispatch instead of one per op. Every dispatch is a
  // wake-up of the worker and of the caller, and on a loaded machine each wake-up waits for
  // the scheduler (measured: 1 and 2 cameras took about the same time, ~30 ms, with ~19
  // dispatches at load 10 on 2 CPUs). The pass stays on the worker, whose 16 MiB stack Eigen's
  // GEMM blocks need.
  auto all = [&](int, int) noexcept {
    single_dispatch = true;
    runImages(images, tokens);
    single_dispatch = false;
  };
  pool->forEach(all);
}

void VisionEncoder::Impl::runImages(std::span<const std::span<const float>> images,
                                    std::span<float> tokens) noexcept {
  // allocation-free
  const Index n = static_cast<Index>(images.size());
  const Index T = n * P, d = dims.d_model, p = dims.patch, S = dims.image_size;
  const float eps = dims.ln_eps;

  // Patches: column py * grid + px of camera c holds the patch's pixels in (channel, y, x)
  // order, i.e. nn.Conv2d(kernel = stride = p)'s weight flattened; each patch row is one
  // contiguous run of p floats in both the image and the column.
  auto extract = [&](int wi, int wc) noexcept {
    const Range r = splitRange(T, wi, wc, 1);
    for (Index col = r.begin; col < r.end; ++col) {
      const Index c = col / P, py = (col % P) / grid, px = col % grid;
      const float* img = images[static_cast<std::size_t>(c)].data();
      float* dst = patches.col(col).data();
      for (Index ch = 0; ch < 3; ++ch) {
        for (Index ky = 0; ky < p; ++ky) {
          const float* src = img + (ch * S + py * p + ky) * S + px * p;
          std::copy_n(src, p, dst + (ch * p + ky) * p);
        }
      }
    }
  };
  par(extract);
  for (Index c = 0; c < n; ++c)
    x.middleCols(c * P, P) = base[static_cast<std::size_t>(c)];
  auto embed = [&](int i, int c) noexcept {
    linearRows(w.patch_embed, patches.leftCols(T), x.leftCols(T), Activation::kNone, true, i, c,
               scratch(i));
  };
  par(embed);

  for (const EncoderBlockWeights& bw : w.blocks) {
    auto ln1 = [&](int i, int c) noexcept {
      layerNormCols(x.leftCols(T), bw.norm1, eps, xn.leftCols(T), i, c);
    };
    par(ln1);
    auto qkv_op = [&](int i, int c) noexcept {
      linearRows(bw.qkv, xn.leftCols(T), qkv.leftCols(T), Activation::kNone, false, i, c,
                 scratch(i));
    };
    par(qkv_op);
    // Each camera's patches attend only each other; workers split the heads.
    auto attn = [&](int i, int c) noexcept {
      for (Index cam = 0; cam < n; ++cam) {
        const Index c0 = cam * P;
        attentionHeads(qkv.block(0, c0, d, P), qkv.block(d, c0, d, P), qkv.block(2 * d, c0, d, P),
                       dims.n_heads, ctx.middleCols(c0, P), scores[static_cast<std::size_t>(i)], i,
                       c);
      }
    };
    par(attn);
    auto out_op = [&](int i, int c) noexcept {
      linearRows(bw.out, ctx.leftCols(T), x.leftCols(T), Activation::kNone, true, i, c, scratch(i));
    };
    par(out_op);
    auto ln2 = [&](int i, int c) noexcept {
      layerNormCols(x.leftCols(T), bw.norm2, eps, xn.leftCols(T), i, c);
    };
    par(ln2);
    auto fc1 = [&](int i, int c) noexcept {
      linearRows(bw.fc1, xn.leftCols(T), hid.leftCols(T), Activation::kGeluTanh, false, i, c,
                 scratch(i));
    };
    par(fc1);
    auto fc2 = [&](int i, int c) noexcept {
      linearRows(bw.fc2, hid.leftCols(T), x.leftCols(T), Activation::kNone, true, i, c, scratch(i));
    };
    par(fc2);
  }

  auto final_ln = [&](int i, int c) noexcept {
    layerNormCols(x.leftCols(T), w.final_norm, eps, xn.leftCols(T), i, c);
  };
  par(final_ln);
  // Pool before projecting: proj is affine and the bins' weights sum to one, so this equals
  // the reference's order (pool, then proj) and costs K instead of P columns.
  const Index k = pool_side;
  auto avg = [&](int wi, int wc) noexcept {
    const Range r = splitRange(n * K, wi, wc, 1);
    for (Index t = r.begin; t < r.end; ++t) {
      const Index cam = t / K, i = (t % K) / k, j = t % k;
      const Index y0 = binBegin(i, grid, k), y1 = binEnd(i, grid, k);
      const Index x0 = binBegin(j, grid, k), x1 = binEnd(j, grid, k);
      auto dst = pooled.col(t);
      dst.setZero();
      for (Index y = y0; y < y1; ++y) {
        for (Index xx = x0; xx < x1; ++xx)
          dst += xn.col(cam * P + y * grid + xx);
      }
      dst /= static_cast<float>((y1 - y0) * (x1 - x0));
    }
  };
  par(avg);
  auto proj = [&](int i, int c) noexcept {
    linearRows(w.proj, pooled.leftCols(n * K), out.leftCols(n * K), Activation::kNone, false, i, c,
               scratch(i));
  };
  par(proj);
  // Column-major [vl_dim, n K] is exactly row-major [n K, vl_dim].
  std::copy_n(out.data(), static_cast<std::size_t>(n * K * dims.vl_dim), tokens.data());
}

}  // namespace drift::vision
