#pragma once
// Internal state of DrifOvHead: weights, statistics, workers and every buffer the forward
// pass needs, all sized at load so that predict() never allocates.

#include <cstdint>
#include <memory>
#include <vector>

#include "policy/head/drifov_head.hpp"
#include "policy/head/head_config.hpp"
#include "policy/head/head_weights.hpp"
#include "policy/head/layers.hpp"
#include "policy/head/normalizer.hpp"
#include "policy/head/thread_pool.hpp"

namespace drift::policy {

struct DrifOvHead::Impl {
  HeadConfig cfg;
  HeadDims dims;
  HeadWeights w;
  NormalizationStats stats;
  std::unique_ptr<ThreadPool> pool;

  // Action-encoder output for the zero seed at t = 0 plus the positional embedding: the
  // request-independent part of every query, computed once at load. [d, H]
  Mat base_query;

  // Feature-frame cache. Valid tokens are packed image first, then text.
  Mat vl_packed;        // [vl_dim, S_max], LayerNorm-ed in place
  Mat mem;              // [d, S_max]
  std::vector<Mat> kv;  // per block [2d, S_max]: K rows then V rows (unpacked attention only)
  // Packed attention (packedGemmEnabled() and d a multiple of 32): every block's memory K and
  // V are kept packed per head for packedGemmF32 (K_h^T as [ceil(S_max/32)][hd][32] panels,
  // then V_h as [ceil(hd/32)][nb][32]), packed by the worker that owns the head, which is
  // the only one reading them.
  // A bf16 head on the VDPBF16PS path (bf16_attention) keeps them as bf16 pairs instead
  // (packPanelsBf16: [ceil(S_max/32)][hd/2][32] and [ceil(hd/32)][ceil(nb/2)][32]) and
  // multiplies both attention products with VDPBF16PS: half the cache's memory and traffic.
  bool packed_attention = false;
  bool bf16_attention = false;
  Eigen::Index kt_size = 0;  // per head: K_h^T panels (floats, or pairs in bf16_attention)
  Eigen::Index v_size = 0;   // per head: V_h panels (likewise)
  std::vector<std::unique_ptr<float[], AlignedFree>> kv_packed;  // per block, head after head
  std::vector<std::unique_ptr<std::uint32_t[], AlignedFree>> kv_pairs;  // bf16_attention
  std::vector<Mat> kv_stage;                                            // per worker [2d, S_max]
  // Per worker: one head's K^T and V over 1 + H tokens (floats, or pairs in bf16_attention).
  std::vector<std::unique_ptr<float[], AlignedFree>> self_packed;
  std::vector<std::unique_ptr<std::uint32_t[], AlignedFree>> self_pairs;
  Eigen::Index n_img = 0;
  Eigen::Index n_txt = 0;
  bool cache_valid = false;
  std::uint64_t cache_seq = 0;
  std::uint64_t cache_hits = 0;    // requests that reused the memory K/V
  std::uint64_t cache_misses = 0;  // requests that recomputed it

  // Per-request scratch.
  Vec state_n;    // [max_state_dim]
  Vec state_h;    // [state_hidden]
  Mat prefix_in;  // [A, H]: m * normalized prefix
  Mat mask_in;    // [A, H]: m
  Mat prefix_h;   // [d, H]
  Mat x;          // [d, 1 + H]: state token, then H action queries
  // The blocks run as one dispatch with 3 barriers per block (runBlocks): every worker keeps
  // its own identical copy of the residual stream x and adds the K-split partial products of
  // all workers to it after each barrier.
  std::vector<Mat> x_worker;      // per worker [d, 1 + H]
  std::vector<Mat> xn_worker;     // per worker [d, 1 + H]: LayerNorm of its x copy
  std::vector<Mat> partial[2];    // [parity][worker] [d, 1 + H]: this worker's K-slice of an
                                  // output projection, double-buffered (see runBlocks)
  Mat qkv;                        // [3d, 1 + H]: rows of each worker's heads written by it
  Mat q;                          // [d, 1 + H]
  std::vector<Mat> ctx_worker;    // per worker [d, 1 + H]: attention output, its heads' rows
  Mat hid;                        // [ffn, 1 + H]
  Mat dec_h;                      // [decoder_hidden, H]
  Mat out_n;                      // [A, H]
  std::vector<Mat> scores;        // per worker [max(S_max, 1 + H), 1 + H]
  std::vector<Vec> gemm_scratch;  // per worker, packed token columns for packedGemm()

  // The heads worker `index` of `count` owns in the blocks: groups whose Q/K/V rows are whole
  // 32-row panels (hd = 16: pairs of heads).
  Range headRange(int index, int count) const noexcept;

  float* scratch(int worker) noexcept {
    return gemm_scratch[static_cast<std::size_t>(worker)].data();
  }

  // Fills base_query, packs the weights as dims.dtype and sizes every buffer. Setup only.
  void prepare(int max_vl_tokens);
  // The forward pass after validation. Allocation-free.
  void forward(const HeadRequest& r, std::span<float> out) noexcept;

 private:
  // Serial: packs the valid tokens (image first, then text) into vl_packed.
  void gatherFeatures(const HeadRequest& r) noexcept;
  // Worker `index`'s share of the memory projection and of every block's memory K/V.
  void featureCache(int index, int count) noexcept;
  // Serial: the normalized state, prefix and mask.
  void prepareTokens(const HeadRequest& r) noexcept;
  // Worker `index`'s rows of the state token and of the queries.
  void encodeTokens(const HeadRequest& r, int index, int count) noexcept;
  void runBlocks(int index, int count) noexcept;
  // Worker `index`'s slice of an output projection's K-split done: after the barrier, add
  // every worker's partial (and the bias) to this worker's residual copy.
  void reducePartials(int index, int count, int parity, const Vec& bias) noexcept;
  // Worker `index`'s share of the final LayerNorm and the decoder.
  void decode(int index, int count) noexcept;
  // Serial: un-normalized actions and the hard prefix copy.
  void writeOutput(const HeadRequest& r, std::span<float> out) noexcept;
};

}  // namespace drift::policy
