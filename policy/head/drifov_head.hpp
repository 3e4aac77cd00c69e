#pragma once
// Public API of the DrifOv one-step action head (seed report: "Overlap-Conditioned Suffix
// Generation", "One-Step Inference"). The InferenceWorker loads one head at setup and calls
// predict() from its (non-RT) inference thread. See docs/head.md.
//
// Thread contract: load() on any setup thread; predict() and invalidateFeatureCache() from
// one thread at a time (the inference thread). The intra-op workers are owned by the head.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "policy/head/weight_type.hpp"

namespace drift::policy {

struct HeadLoadOptions {
  std::string weights_path;  // safetensors exported by tools/reference/export_safetensors.py
  std::string stats_path;    // normalizer statistics (JSON), see normalizer.hpp
  int embodiment_id = 0;     // only this slice of the embodiment-specific layers is loaded
  int threads = 1;           // intra-op worker threads
  std::vector<int> cpus;     // worker i pinned to cpus[i % size]; empty: not pinned
  int max_vl_tokens = 512;   // capacity for backbone tokens per request (buffers sized here)
  WeightType dtype = WeightType::kF32;  // see weight_type.hpp
};

// Dimensions as read from the weight file metadata and the stats file.
struct HeadDims {
  int n_blocks = 0;
  int d_model = 0;
  int n_heads = 0;
  int ffn_dim = 0;
  int horizon = 0;        // H: rows of every output chunk
  int vl_dim = 0;         // D_vl: width of one backbone token
  int max_state_dim = 0;  // padded model widths
  int max_action_dim = 0;
  int state_dim = 0;  // physical widths of this embodiment (from the stats file)
  int action_dim = 0;
  int max_vl_tokens = 0;
  bool prefix_conditioning = true;  // false: the unconditioned baseline
  int max_offset_steps = -1;        // trained execution offsets 0 .. this; -1 = not stated
  WeightType dtype = WeightType::kF32;
  bool bf16_dot = false;         // bf16 weights multiplied with VDPBF16PS (else FP32 kernels)
  std::size_t weight_bytes = 0;  // linear weights as held after packing
};

// One request. Every array is in physical units (the head normalizes inside) and row-major.
struct HeadRequest {
  std::span<const float> vl_tokens;           // [S, vl_dim], S <= max_vl_tokens
  std::span<const std::uint8_t> is_image;     // [S]: nonzero = image token, zero = text
  std::span<const std::uint8_t> token_valid;  // [S]: zero = padding, never attended
  // Identifies the feature frame: while it is unchanged the memory K/V cache is reused and
  // vl_tokens/is_image/token_valid are not read. Change it whenever the features change.
  std::uint64_t feature_seq = 0;
  std::span<const float> state;               // [state_dim]
  std::span<const float> prefix;              // [L, action_dim] committed rows
  std::span<const std::uint8_t> prefix_mask;  // [L, action_dim] validity; empty = all valid
  int prefix_len = 0;                         // L in [0, H - 1]
  int offset = 0;                             // execution offset d in [0, L]
};

enum class HeadStatus {
  kOk = 0,
  kBadTokenShape,  // vl_tokens not a multiple of vl_dim or masks of the wrong length
  kTooManyTokens,  // S > max_vl_tokens
  kBadStateShape,
  kBadPrefixLength,      // L outside [0, H - 1]
  kOffsetExceedsPrefix,  // offset > L: the prefix would expire before the chunk starts
  kNegativeOffset,
  kBadPrefixShape,
  kBadOutputShape,   // out must hold H * action_dim floats
  kNonFiniteInput,   // NaN/inf in state or committed prefix values
  kNonFiniteTokens,  // NaN/inf in a VL token (padding included)
};

// A static, human-readable explanation of a status (no allocation).
const char* headStatusMessage(HeadStatus s) noexcept;

class DrifOvHead {
 public:
  // Reads the weights (F32/BF16/F16 -> f32), validates every tensor against the metadata
  // config, loads the normalizer, allocates every buffer and starts the pinned workers.
  static Result<DrifOvHead> load(const HeadLoadOptions& options);

  DrifOvHead(DrifOvHead&&) noexcept;
  DrifOvHead& operator=(DrifOvHead&&) noexcept;
  ~DrifOvHead();

  const HeadDims& dims() const noexcept;

  // One-step inference (zero action seed, t = 0, one evaluation) followed by the hard prefix
  // copy: out[h, j] = prefix[h, j] bit for bit where h < L and the mask is set, otherwise
  // the generated action. `out` is [H, action_dim], physical units. On an error status out
  // is left untouched. Allocation-free after load; noexcept.
  HeadStatus predict(const HeadRequest& request, std::span<float> out) noexcept;

  // How often predict() reused the memory K/V (same feature_seq) or recomputed it; counted
  // by successful predictions. Same thread as predict().
  struct CacheStats {
    std::uint64_t hits = 0;
    std::uint64_t misses = 0;
  };
  CacheStats cacheStats() const noexcept;

  // Forces the next predict() to recompute the memory K/V. Allocation-free.
  void invalidateFeatureCache() noexcept;

  struct Impl;

 private:
  explicit DrifOvHead(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace drift::policy
