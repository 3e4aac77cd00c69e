#pragma once
// The head's parameters as f32 Eigen matrices, loaded from a safetensors file for one
// embodiment (the other embodiments' slices of W[E, in, out] are never read).

#include <string>
#include <vector>

#include "base/result.hpp"
#include "policy/head/head_config.hpp"
#include "policy/head/layers.hpp"
#include "policy/head/safetensors.hpp"

namespace drift::policy {

struct BlockWeights {
  NormWeights norm1;
  // self_attn.qkv [3d, d] (q, k, v stacked as torch's chunk(3)) as three [d, d] layers, so
  // that a worker's heads are whole panels of each (head-aligned splits, head_forward.cpp).
  LinearWeights self_q, self_k, self_v;
  LinearWeights self_out;
  NormWeights norm2;
  LinearWeights cross_q;
  LinearWeights cross_kv;  // [2d, d]: k, v stacked
  LinearWeights cross_out;
  NormWeights norm3;
  LinearWeights ffn1;
  LinearWeights ffn2;
};

struct HeadWeights {
  NormWeights vl_norm;
  LinearWeights vl_proj;
  LinearWeights state1, state2;                 // embodiment slice
  LinearWeights action1, action2, action3;      // embodiment slice
  LinearWeights prefix1, prefix2, prefix_mask;  // only with prefix conditioning
  Mat overlap_emb;                              // [d, H]: column L
  Mat offset_emb;                               // [d, H]: column offset
  Mat pos_emb;                                  // [d, H]: column h
  std::vector<BlockWeights> blocks;
  NormWeights final_norm;
  LinearWeights dec1, dec2;  // embodiment slice
};

// Checks that the file holds exactly the tensors of `cfg` with the right shapes (an error
// names the first missing, unexpected or mis-shaped tensor) and loads `embodiment`'s slice.
Result<HeadWeights> loadHeadWeights(const SafetensorsFile& file, const HeadConfig& cfg,
                                    int embodiment);

// Packs every linear layer for packedGemm() as `type` (see packed_gemm.hpp; on the baseline
// ISA path bf16 only rounds the weights): the per-request layers multiply `request_cols` token
// columns, the layers applied to the memory tokens (vl_proj, cross_attn.kv, once per feature frame)
// `memory_cols`. Returns the per-worker scratch, in floats, the largest of them needs.
// Setup only.
Eigen::Index packHeadWeights(HeadWeights& w, Eigen::Index request_cols, Eigen::Index memory_cols,
                             WeightType type);

// Bytes of linear weights the head holds once packed (the resident weights).
std::size_t headWeightBytes(const HeadWeights& w);

}  // namespace drift::policy
