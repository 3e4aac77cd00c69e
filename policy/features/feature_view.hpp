#pragma once
// FeatureView: the vision-language features one inference request runs on, with the identity
// of the observation they were computed from (docs/vision.md). Produced by a feature provider
// (simulated scene, or the shm feature board fed by the built-in encoder, an external
// backbone process or a DDS bridge), consumed by the head planner. Non-owning.

#include <cstdint>
#include <span>

namespace drift::policy {

struct FeatureView {
  std::span<const float> tokens;      // [S, D_vl]
  std::span<const uint8_t> is_image;  // [S]
  std::span<const uint8_t> valid;     // [S]
  uint64_t feature_seq = 0;           // the head's K/V cache key
  int64_t obs_step = -1;              // action step of the observation; -1 = the request's
  int64_t obs_capture_ns = 0;         // CLOCK_MONOTONIC capture time (oldest frame), 0 = none
  int64_t obs_state_ns = 0;           // time of the robot state paired with the frames
  uint64_t obs_frame_seq0 = 0;        // frame_seq of camera 0's frame (provenance)
};

}  // namespace drift::policy
