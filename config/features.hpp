#pragma once
// `policy.features` (parsed by config::loadConfig(); absent = sim with the defaults): where the
// head's vision-language features come from (docs/vision.md).
//   sim      encoded from the simulated scene's goal (docs/sim_features.md); no cameras
//   mujoco   encoded from the MuJoCo scene's ground truth, the cube's pose
//            (docs/mujoco_features.md); needs hal.type mujoco, no cameras
//   builtin  the C++ vision encoder on the cameras' frames, in the daemon (CPU)
//   shm      an external backbone process reads the observation board and writes the
//            feature board (tools/drift_vision.py), e.g. the GR00T VLM on a GPU
//   dds      a backbone on another host: observations out, features back over Cyclone DDS
// Every source other than sim and mujoco writes the shm feature board; the inference worker reads
// only that board, checks the age of the observation the features came from, and never starts a
// request on stale frames or features.

#include <cstdint>
#include <string>

namespace drift::config {

enum class FeatureSourceKind : uint8_t { kSim, kBuiltin, kShm, kDds, kMujoco };

const char* toString(FeatureSourceKind k);

struct DdsFeatureConfig {
  uint32_t domain = 0;
  std::string cyclonedds_config;                 // Cyclone XML (absolute); "" = CYCLONEDDS_URI
  std::string topic_prefix = "rt/drift/vision";  // <prefix>/observation, <prefix>/features
  std::string robot;                             // robot name in the messages; robot.name
  bool check_robot = true;                       // drop features that name another robot
};

struct FeatureSourceConfig {
  FeatureSourceKind kind = FeatureSourceKind::kSim;
  // sim, mujoco
  int image_tokens = 4;
  int text_tokens = 2;
  // builtin, shm, dds
  std::string instruction;             // task instruction, written to the observation board
  double max_observation_age_s = 0.3;  // features from an older observation start no request
  uint32_t max_tokens = 64;            // feature board capacity S_max (shm, dds)
  std::string observation_board;       // shm names; default <queue.shm_name>.obs / .feat
  std::string feature_board;
  // builtin
  std::string encoder_weights;  // safetensors of tools/reference/export_vision_encoder.py
  int encoder_threads = 1;
  double encoder_rate_hz = 15.0;  // at most this many encodings per second
  // dds
  DdsFeatureConfig dds;

  // Encoded in the daemon from a simulator's state (no cameras, no boards).
  bool encodedInProcess() const {
    return kind == FeatureSourceKind::kSim || kind == FeatureSourceKind::kMujoco;
  }
  bool usesBoards() const { return !encodedInProcess(); }
};

}  // namespace drift::config
