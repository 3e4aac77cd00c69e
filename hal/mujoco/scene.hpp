#pragma once
// The MuJoCo pick-and-place scene: loading an MJCF, checking it against the robot: section,
// placing the cube for a seed, and the task's ground truth and success detector. Shared by the
// MuJoCo HAL, the scripted expert (policy.source mujoco_expert), drift-mujoco-demo and tests;
// it knows nothing of the executor or the queue.
//
// Scene conventions (models/mujoco/pick_place.xml; docs/mujoco.md): every robot joint is driven
// by the MJCF actuator of the same name (a PD servo on one joint: gaintype fixed, biastype
// affine, gainprm = kp, biasprm = 0 -kp -kd, forcerange = +-effort limit, the joint's range =
// the position limits); the task objects are the free body `cube` with geom `cube`, the site
// `target` (a box: the region the cube's centre must end in), the site `tcp` between the
// fingers and the geoms `finger_left` / `finger_right`.

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "config/config.hpp"

namespace drift::hal {

struct MjModelDeleter {
  void operator()(mjModel* m) const noexcept { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const noexcept { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// Loads an MJCF file; the error carries MuJoCo's message (with the file and line it names).
Result<MjModelPtr> loadMjcf(const std::string& path);
// A fresh mjData for `m` (the only allocation; every step afterwards uses its arena).
Result<MjDataPtr> makeMjData(const mjModel* m);

// Addresses of the robot joints and the task objects in one model.
struct SceneIndex {
  std::vector<int> actuator;  // per robot joint
  std::vector<int> joint;     // per robot joint: the actuator's joint
  std::vector<int> qpos;      // per robot joint
  std::vector<int> dof;       // per robot joint
  int cube_body = -1;
  int cube_qpos = -1;  // 7 values: position, quaternion (w x y z)
  int cube_dof = -1;   // 6 values
  int cube_geom = -1;
  int target_site = -1;
  int tcp_site = -1;
  std::array<int, 2> finger_geom{-1, -1};
};

// Finds and checks everything of the conventions above against `robot`; every mismatch is an
// error naming the MJCF file and the joint (or object) and both values.
Result<SceneIndex> indexScene(const mjModel* m, const config::RobotConfig& robot,
                              const std::string& path);

// Resets `d` to the model's qpos0, sets the robot joints to `q` (if not empty) and places the
// cube on the table at a pose drawn from `seed` inside the configured ranges; runs mj_forward.
void resetScene(const mjModel* m, mjData* d, const SceneIndex& ix,
                const config::MujocoHalConfig& cfg, const std::vector<double>& q);

// Contacts of one instant.
struct ContactCounts {
  uint32_t total = 0;    // every active contact
  uint32_t fingers = 0;  // between a finger and the cube
  uint32_t table = 0;    // between the cube and anything that is not a finger
};
ContactCounts countContacts(const mjModel* m, const mjData* d, const SceneIndex& ix) noexcept;

// The task's success: the cube's centre inside the target region (x, y within the site's
// half sizes, resting at table height within 1 cm), at rest (< 2 cm/s), and released (no finger
// touches it). RT-safe.
struct TaskState {
  bool in_target = false;
  bool released = false;
  bool at_rest = false;
  bool success() const { return in_target && released && at_rest; }
};
TaskState evaluateTask(const mjModel* m, const mjData* d, const SceneIndex& ix) noexcept;

}  // namespace drift::hal
