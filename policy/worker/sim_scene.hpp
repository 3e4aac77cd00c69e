#pragma once
// The simulated scene and its `sim` feature encoding (docs/sim_features.md): a cyclic
// sequence of joint-space goals, advanced when the robot has held the current goal, encoded
// deterministically into VL tokens so the head can run closed loop before cameras exist.
//
// Thread contract: one thread (the inference worker, or the evaluation loop).

#include <cstdint>
#include <span>
#include <vector>

#include "policy/worker/worker_config.hpp"

namespace drift::policy {

class SimScene {
 public:
  SimScene(SceneConfig cfg, double action_hz);
  // Advances the goal once the measured positions stayed within tolerance for goal_hold_s.
  // Returns true if the goal changed.
  bool update(std::span<const double> q, int64_t step);
  const std::vector<double>& goal() const { return cfg_.goals[index_]; }
  size_t goalIndex() const { return index_; }
  uint64_t goalsReached() const { return reached_; }
  uint64_t featureSeq() const { return feature_seq_; }
  int taskId() const { return cfg_.task_id; }

 private:
  SceneConfig cfg_;
  double action_hz_;
  size_t index_ = 0;
  uint64_t reached_ = 0;
  uint64_t feature_seq_ = 1;
  int64_t inside_since_ = -1;
};

// Writes the tokens of docs/sim_features.md: tokens [S_img + S_txt, vl_dim], is_image, valid.
void encodeSimFeatures(std::span<const double> goal, int task_id, int image_tokens, int text_tokens,
                       int vl_dim, std::span<float> tokens, std::span<uint8_t> is_image,
                       std::span<uint8_t> valid);

}  // namespace drift::policy
