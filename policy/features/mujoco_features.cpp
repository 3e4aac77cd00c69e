#include "policy/features/mujoco_features.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "policy/worker/sim_scene.hpp"

namespace drift::policy {

namespace {

// The scene's constants (models/mujoco/pick_place.xml), as the Python mirror's.
constexpr double kTargetX = 0.45;
constexpr double kTargetY = -0.2;
constexpr double kRestZ = 0.42;  // table top 0.4 + the cube's half size 0.02
constexpr double kXyScale = 0.2;
constexpr double kZScale = 0.1;
constexpr double kQuantum = 4096.0;

double quantize(double v) {
  // nearbyint in the default rounding mode (ties to even), as numpy's round.
  return std::nearbyint(v * kQuantum) / kQuantum;
}

}  // namespace

MujocoObs mujocoObservation(std::span<const double, 3> pos, std::span<const double, 4> quat) {
  const double w = quat[0], x = quat[1], y = quat[2], z = quat[3];
  const double yaw4 = 4.0 * std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return {quantize((pos[0] - kTargetX) / kXyScale), quantize((pos[1] - kTargetY) / kXyScale),
          quantize((pos[2] - kRestZ) / kZScale), quantize(std::sin(yaw4)),
          quantize(std::cos(yaw4))};
}

void encodeMujocoFeatures(const MujocoObs& o, int image_tokens, int text_tokens, int vl_dim,
                          std::span<float> tokens, std::span<uint8_t> is_image,
                          std::span<uint8_t> valid) {
  // docs/sim_features.md's formula with the observation in place of the goal, task id 0.
  encodeSimFeatures(o, 0, image_tokens, text_tokens, vl_dim, tokens, is_image, valid);
}

MujocoFeatures::MujocoFeatures(const hal::TruthBoard& board, const FeatureSourceConfig& f,
                               int vl_dim)
    : board_(board),
      image_tokens_(f.image_tokens),
      text_tokens_(f.text_tokens),
      vl_dim_(vl_dim),
      tokens_(static_cast<size_t>(f.image_tokens + f.text_tokens) * static_cast<size_t>(vl_dim)),
      is_image_(static_cast<size_t>(f.image_tokens + f.text_tokens)),
      valid_(static_cast<size_t>(f.image_tokens + f.text_tokens)) {}

FeatureGate MujocoFeatures::acquire(int64_t /*now_ns*/, FeatureView& out) {
  if (!board_.read(truth_)) {
    unreadable_.fetch_add(1, std::memory_order_relaxed);
    return FeatureGate::kNoFeatures;
  }
  const MujocoObs o = mujocoObservation(truth_.cube_pos, truth_.cube_quat);
  const uint64_t seq = seq_.load(std::memory_order_relaxed);
  if (seq == 0 || o != last_) {
    encodeMujocoFeatures(o, image_tokens_, text_tokens_, vl_dim_, tokens_, is_image_, valid_);
    last_ = o;
    seq_.store(seq + 1, std::memory_order_relaxed);
    encodings_.fetch_add(1, std::memory_order_relaxed);
  }
  out.tokens = tokens_;
  out.is_image = is_image_;
  out.valid = valid_;
  out.feature_seq = seq_.load(std::memory_order_relaxed);
  // The truth is read at the request, right after the joint state the worker passes (at most
  // one tick newer): the request's step. SceneTruth::ticks cannot name it: it counts simulated
  // ticks, which fall behind the executor's tick count by every missed period.
  out.obs_step = -1;
  out.obs_capture_ns = 0;
  out.obs_state_ns = 0;
  out.obs_frame_seq0 = 0;
  return FeatureGate::kOk;
}

std::string MujocoFeatures::statsJson() const {
  constexpr auto r = std::memory_order_relaxed;
  return nlohmann::json{{"source", "mujoco"},
                        {"feature_seq", seq_.load(r)},
                        {"encodings", encodings_.load(r)},
                        {"unreadable", unreadable_.load(r)}}
      .dump();
}

}  // namespace drift::policy
