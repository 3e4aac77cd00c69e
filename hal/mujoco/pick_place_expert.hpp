#pragma once
// PickPlaceExpert: the scripted expert of the pick-and-place scene. From the ground truth (the
// robot's joints, the cube's pose: hal/mujoco/truth_board.hpp) it plans joint-space keyframes —
// above the cube, down, close, lift, over the target, down, open, up — each solved by damped
// least-squares inverse kinematics of the `tcp` site (pointing down, the fingers across two cube
// faces) on its own copy of the model. A move between keyframes follows a straight tcp line:
// IK solutions every centimetre (warm-started from the previous one, so the arm never switches
// configuration mid-move and the fingers cannot swing through the table or the cube), timed by
// one minimum-jerk profile over the whole move (sampleExpertPlan).
//
// The robot joint named `gripper` is the gripper (its value: one finger's opening, m); every
// other robot joint takes part in the IK.
//
// Thread contract: one thread at a time (the IK writes the expert's own mjData).

#include <memory>
#include <string>
#include <vector>

#include "hal/mujoco/scene.hpp"
#include "hal/mujoco/truth_board.hpp"

namespace drift::hal {

struct ExpertKeyframe {
  double t = 0.0;         // s from the plan's start
  std::vector<double> q;  // one value per robot joint
  const char* phase = "";
  // IK solutions along the straight tcp line from the previous keyframe to this one (the last
  // equals q); empty: a joint-space segment (the tcp does not move, only the gripper).
  std::vector<std::vector<double>> path;
};

// Position of the plan at `t` s (a minimum-jerk profile per move, linear between the IK points
// of its path; holds the last keyframe). RT-safe.
void sampleExpertPlan(const std::vector<ExpertKeyframe>& plan, double t, double* q) noexcept;

class PickPlaceExpert {
 public:
  static Result<std::unique_ptr<PickPlaceExpert>> create(const std::string& mjcf,
                                                         const config::RobotConfig& robot);
  // Keyframes from truth.q (t = 0) to the cube released over the target; `speed` divides every
  // segment's duration. An error names the phase whose pose the IK could not reach.
  Result<std::vector<ExpertKeyframe>> plan(const SceneTruth& truth, double speed);

  // The joint positions that put the tcp at `pos` pointing down with the finger axis at `yaw`
  // (world, rad), starting from `q` (robot joints; the gripper entry is kept). False if the
  // residual stays above 1 mm / 0.01 rad.
  bool solveIk(const double pos[3], double yaw, std::vector<double>& q);
  // Position / orientation residual of the last solveIk() (m, rad).
  double lastPositionError() const { return last_ep_; }
  double lastOrientationError() const { return last_er_; }

 private:
  PickPlaceExpert() = default;
  MjModelPtr model_;
  MjDataPtr data_;
  SceneIndex ix_;
  config::RobotConfig robot_;
  int gripper_ = -1;      // robot joint index
  std::vector<int> arm_;  // robot joint indices in the IK
  double last_ep_ = 0.0;
  double last_er_ = 0.0;
};

}  // namespace drift::hal
