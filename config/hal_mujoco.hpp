#pragma once
// `hal.mujoco`: the MuJoCo physics HAL (docs/mujoco.md): which MJCF scene, the physics substeps
// per motor tick, the seed of the scene randomisation, and the cameras it renders offscreen into
// the observation board. Parsed and validated by config::loadConfig() with the robot of the
// same file; the MJCF itself is loaded and checked against robot: when the HAL is configured.

#include <cstdint>
#include <string>
#include <vector>

namespace drift::config {

struct MujocoCameraConfig {
  std::string name;      // a <camera> of the MJCF
  double fps = 10.0;     // in simulated time
  uint32_t width = 224;  // rendered size (one size for every camera: the observation board's)
  uint32_t height = 224;
};

struct MujocoHalConfig {
  std::string model;                     // absolute path of the MJCF file
  uint64_t seed = 1;                     // cube start pose; same seed -> same run, bit for bit
  uint32_t substeps = 2;                 // physics steps per motor tick (timestep = period/n)
  bool gravity_compensation = true;      // the motor controller cancels gravity, as arms do
  std::vector<double> initial_position;  // per robot joint; empty = the model's qpos0
  std::vector<double> cube_x;            // [min, max] of the cube's start x (world, m)
  std::vector<double> cube_y;            // [min, max] of the cube's start y
  double cube_yaw = 0.6;                 // start yaw uniform in [-cube_yaw, cube_yaw] rad
  std::vector<MujocoCameraConfig> cameras;
  std::string observation_board;  // shm name; default queue.shm_name + "-obs"
};

struct MujocoExpertConfig {
  double speed = 1.0;           // scales every segment's duration (2 = twice as fast)
  uint32_t republish_rows = 0;  // publish the next chunk when this many rows remain; 0 = H/2
};

}  // namespace drift::config
