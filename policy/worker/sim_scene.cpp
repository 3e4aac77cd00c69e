#include "policy/worker/sim_scene.hpp"

#include <cmath>

namespace drift::policy {

SimScene::SimScene(SceneConfig cfg, double action_hz)
    : cfg_(std::move(cfg)), action_hz_(action_hz) {}

bool SimScene::update(std::span<const double> q, int64_t step) {
  if (cfg_.goals.empty()) return false;  // camera features without a scored scene
  const auto& g = goal();
  double err = 0.0;
  for (size_t j = 0; j < g.size() && j < q.size(); ++j)
    err = std::max(err, std::abs(q[j] - g[j]));
  if (err > cfg_.goal_tolerance) {
    inside_since_ = -1;
    return false;
  }
  if (inside_since_ < 0) inside_since_ = step;
  if (static_cast<double>(step - inside_since_) < cfg_.goal_hold_s * action_hz_) return false;
  index_ = (index_ + 1) % cfg_.goals.size();
  ++reached_;
  ++feature_seq_;
  inside_since_ = -1;
  return true;
}

void encodeSimFeatures(std::span<const double> goal, int task_id, int image_tokens, int text_tokens,
                       int vl_dim, std::span<float> tokens, std::span<uint8_t> is_image,
                       std::span<uint8_t> valid) {
  const size_t d = static_cast<size_t>(vl_dim);
  for (int t = 0; t < image_tokens; ++t) {
    for (size_t i = 0; i < d; ++i) {
      const double n = static_cast<double>(static_cast<size_t>(t) * d + i) + 1.0;
      double dot = 0.0;
      for (size_t j = 0; j < goal.size(); ++j) {
        dot += std::sin(12.9898 * n + 78.233 * static_cast<double>(j + 1)) * goal[j];
      }
      const double f = 0.5 + 1.5 * (0.5 + 0.5 * std::sin(4.1414 * n));
      const double phi = 3.14159265 * std::sin(2.7183 * n);
      tokens[static_cast<size_t>(t) * d + i] = static_cast<float>(std::cos(f * dot + phi));
    }
    is_image[static_cast<size_t>(t)] = 1;
    valid[static_cast<size_t>(t)] = 1;
  }
  for (int t = 0; t < text_tokens; ++t) {
    const size_t row = static_cast<size_t>(image_tokens + t);
    for (size_t i = 0; i < d; ++i) {
      tokens[row * d + i] = static_cast<float>(
          std::sin(0.5 * (task_id + 1) * static_cast<double>(i + 1) + 1.3 * (t + 1)));
    }
    is_image[row] = 0;
    valid[row] = 1;
  }
}

}  // namespace drift::policy
