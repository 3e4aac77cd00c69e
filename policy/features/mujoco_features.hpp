#pragma once
// MujocoFeatures (policy.features.source mujoco, docs/mujoco_features.md): the inference
// worker's FeatureProvider on the MuJoCo HAL's ground truth. At each request it reads the truth
// board (the cube's pose of the latest tick, under its seqlock), forms the documented
// observation vector and encodes it with the deterministic cosine formula of
// docs/sim_features.md. Privileged low-dimensional state instead of cameras: the head learns
// the task from the cube's pose, not from pixels. The Python mirror is
// tools/reference/train/mujoco_features.py.
//
// Thread contract: construction from the owner (daemon) thread; acquire() from the inference
// thread only; statsJson() from any thread.

#include <array>
#include <atomic>
#include <span>
#include <string>
#include <vector>

#include "hal/mujoco/truth_board.hpp"
#include "policy/features/feature_config.hpp"
#include "policy/features/feature_provider.hpp"

namespace drift::policy {

inline constexpr int kMujocoObsDim = 5;
using MujocoObs = std::array<double, kMujocoObsDim>;

// The observation vector of docs/mujoco_features.md (rounded to 1/4096) of a cube pose
// (position m, quaternion w x y z).
MujocoObs mujocoObservation(std::span<const double, 3> pos, std::span<const double, 4> quat);

// Tokens [image_tokens + text_tokens, vl_dim], is_image, valid of one observation vector.
void encodeMujocoFeatures(const MujocoObs& o, int image_tokens, int text_tokens, int vl_dim,
                          std::span<float> tokens, std::span<uint8_t> is_image,
                          std::span<uint8_t> valid);

class MujocoFeatures final : public FeatureProvider {
 public:
  // `board` (the HAL's) outlives this provider; `vl_dim` is the head's token width.
  MujocoFeatures(const hal::TruthBoard& board, const FeatureSourceConfig& f, int vl_dim);

  FeatureGate acquire(int64_t now_ns, FeatureView& out) override;

  // {"source":"mujoco","encodings":...,"feature_seq":...,"obs":[...]} for the report.
  std::string statsJson() const;

 private:
  const hal::TruthBoard& board_;
  int image_tokens_;
  int text_tokens_;
  int vl_dim_;
  std::vector<float> tokens_;
  std::vector<uint8_t> is_image_;
  std::vector<uint8_t> valid_;
  MujocoObs last_{};
  hal::SceneTruth truth_{};  // acquire()'s copy (too large for a stack frame we care about)
  // Written by the inference thread; relaxed: statistics for the report.
  std::atomic<uint64_t> seq_{0};
  std::atomic<uint64_t> encodings_{0};
  std::atomic<uint64_t> unreadable_{0};
};

}  // namespace drift::policy
