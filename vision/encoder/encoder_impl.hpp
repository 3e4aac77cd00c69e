#pragma once
// Internal state of VisionEncoder: weights, workers and every buffer of the forward pass,
// all sized at load so that encode() never allocates. Activations are column-major
// [features, tokens] as in the head (policy/head/layers.hpp): camera c's patch tokens are
// columns [c * P, (c + 1) * P) of every [*, max_cameras * P] buffer.

#include <memory>
#include <vector>

#include "policy/head/layers.hpp"
#include "policy/head/thread_pool.hpp"
#include "vision/encoder/encoder_config.hpp"
#include "vision/encoder/tokenizer.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {

// The head's building blocks (policy/head/), which the encoder reuses.
using policy::Activation;
using policy::attentionHeads;
using policy::layerNormCols;
using policy::linearRows;
using policy::LinearWeights;
using policy::Mat;
using policy::NormWeights;
using policy::packedScratchSize;
using policy::Range;
using policy::splitRange;
using policy::ThreadPool;
using policy::Vec;

struct EncoderBlockWeights {
  NormWeights norm1;
  LinearWeights qkv;  // [3d, d]: q, k, v stacked as torch's chunk(3)
  LinearWeights out;
  NormWeights norm2;
  LinearWeights fc1;
  LinearWeights fc2;
};

struct EncoderWeights {
  LinearWeights patch_embed;  // [d, 3 p p], input rows ordered (channel, y, x)
  Mat pos_emb;                // [d, P]
  Mat cam_emb;                // [d, max_cameras of the file]
  std::vector<EncoderBlockWeights> blocks;
  NormWeights final_norm;
  LinearWeights proj;  // [vl_dim, d]
  Mat text_emb;        // [vl_dim, V]
  Mat text_pos;        // [vl_dim, max_text_tokens]
};

struct VisionEncoder::Impl {
  EncoderDims dims;
  EncoderWeights w;
  Tokenizer tokenizer;
  std::unique_ptr<ThreadPool> pool;
  int max_cameras = 0;  // as given to load()
  Eigen::Index grid = 0, P = 0, K = 0, pool_side = 0;

  // Per-camera base of the residual stream: pos_emb + cam_emb[c], [d, P] each, so the patch
  // embedding accumulates onto it (one pass less over x).
  std::vector<Mat> base;
  Mat patches;                    // [3 p p, C P]
  Mat x;                          // [d, C P] residual stream
  Mat xn;                         // [d, C P] LayerNorm output
  Mat qkv;                        // [3d, C P]
  Mat ctx;                        // [d, C P]
  Mat hid;                        // [ffn, C P]
  Mat pooled;                     // [d, C K]
  Mat out;                        // [vl_dim, C K]
  std::vector<Mat> scores;        // per worker [P, P]
  std::vector<Vec> gemm_scratch;  // per worker, packed token columns for packedGemm()

  // True while runImages() runs inside one dispatch on the single worker: par() then calls
  // the op directly. Written and read by that worker only (the dispatch orders it).
  bool single_dispatch = false;

  // Runs f(index, count) on every worker, or inline as (0, 1) inside the single dispatch.
  template <typename F>
  void par(F& f) noexcept {  // allocation-free
    if (single_dispatch) {
      f(0, 1);
    } else {
      pool->forEach(f);
    }
  }

  float* scratch(int worker) noexcept {
    return gemm_scratch[static_cast<std::size_t>(worker)].data();
  }

  // Packs the weights, fills base and sizes every buffer. Setup only.
  void prepare();
  // The image path after validation, for n cameras, into `tokens` [n K, vl_dim] row-major.
  // Allocation-free.
  void forwardImages(std::span<const std::span<const float>> images,
                     std::span<float> tokens) noexcept;
  // The ops of forwardImages(), each through par(). Allocation-free.
  void runImages(std::span<const std::span<const float>> images, std::span<float> tokens) noexcept;
};

Result<EncoderWeights> loadEncoderWeights(const SafetensorsFile& file, const EncoderDims& d);

}  // namespace drift::vision
