#pragma once
// How a head stores and multiplies its linear weights (`policy.builtin.model.dtype`).

namespace drift::policy {

// kF32: FP32 weights and products. kBf16: the linear layers' weight matrices rounded to bf16
// (nearest, ties to even) at load and stored as bf16; products with AVX512_BF16 VDPBF16PS
// where the CPU has it (tokens rounded to bf16 per product, FP32 accumulation), otherwise the
// FP32 kernels on the rounded weights. Biases, LayerNorm and embeddings stay FP32.
enum class WeightType { kF32, kBf16 };

inline const char* weightTypeName(WeightType t) noexcept {
  return t == WeightType::kBf16 ? "bf16" : "f32";
}

}  // namespace drift::policy
