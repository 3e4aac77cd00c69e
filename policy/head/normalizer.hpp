#pragma once
// State/action normalization from a statistics file (JSON), per joint group.
//
// File: {"state": [group, ...], "action": [group, ...]}; groups are concatenated in order
// and define state_dim / action_dim. A group is
//   {"name": "arm", "mode": "min_max" | "percentile" | "mean_std" | "identity",
//    "clip": <number, optional>, "min", "max", "mean", "std", "q01", "q99": [dim floats]}
// Only the arrays the mode needs are required; every array present must have the group's
// dim. Modes:
//   min_max     y = 2 (x - min) / (max - min) - 1    (maps [min, max] to [-1, 1])
//   percentile  the same with q01 / q99
//   mean_std    y = (x - mean) / std
//   identity    y = x
// Degenerate ranges (max - min <= 1e-6, std <= 1e-6): y = 0 on the way in, and x = min
// (or mean) on the way out, so a constant joint stays constant and never divides by zero.
// With "clip": c, y is clipped to [-c, c] on the way in and before un-applying on the way
// out. Padding to the model's max dims and slicing back are done by padTo()/unnormalize().

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::policy {

enum class NormMode { kMinMax, kPercentile, kMeanStd, kIdentity };

class Normalizer {
 public:
  Normalizer() = default;
  std::size_t dim() const { return lo_.size(); }

  // out[0, dim) = normalize(in[0, dim)); out[dim, out.size()) = 0 (padding). RT-safe.
  void normalizePadded(std::span<const float> in, std::span<float> out) const noexcept;
  // out[j] = unnormalize(in[j]) for j < dim (slicing off the padding). RT-safe.
  void unnormalize(std::span<const float> in, std::span<float> out) const noexcept;
  // Per-coordinate forms. RT-safe.
  float normalizeOne(std::size_t j, float x) const noexcept;
  float unnormalizeOne(std::size_t j, float y) const noexcept;

 private:
  friend struct NormalizerBuilder;
  std::vector<NormMode> mode_;
  std::vector<float> lo_;    // min / q01 / mean
  std::vector<float> hi_;    // max / q99 / std
  std::vector<float> clip_;  // +inf when the group has no clip
};

struct NormalizationStats {
  Normalizer state;
  Normalizer action;
  static Result<NormalizationStats> load(const std::string& path);
  static Result<NormalizationStats> fromJson(const std::string& text, const std::string& what);
};

}  // namespace drift::policy
