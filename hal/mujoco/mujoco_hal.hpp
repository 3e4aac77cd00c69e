#pragma once
// MujocoHal (hal.type mujoco): the robot is a MuJoCo model (docs/mujoco.md).
//
// Lock-step: write() advances the simulation by exactly one motor period (hal.mujoco.substeps
// physics steps of period/substeps each), so simulated time is tick count x period whatever the
// wall clock does; the RT loop's pacing (driftd --sim-speed) only decides how fast ticks come.
// The same seed and the same command sequence give bit-identical trajectories.
//
// Commands use the PD interface of the motor HALs: each joint's MJCF actuator is a PD servo
// whose gains are set from the command's kp/kd every tick (kDamp: kp = 0; kDisabled: both 0);
// feed-forward velocity and effort enter as kd*v + tau_ff applied torque, clamped to the effort
// limit. With hal.mujoco.gravity_compensation the controller also cancels the arm's bias forces
// (gravity, Coriolis), as the firmware of torque-controlled arms does.
//
// Cameras (hal.mujoco.cameras) are rendered offscreen by a non-RT thread from a snapshot of the
// tick at each frame instant (hal/mujoco/renderer.hpp) into the observation board.
//
// Thread contract: configure/activate/deactivate from the owner thread; read/write from the RT
// thread only; truth() from any thread; model()/data() only while the executor is stopped.

#include <memory>
#include <vector>

#include "hal/mujoco/scene.hpp"
#include "hal/mujoco/truth_board.hpp"
#include "hal/robot_hal.hpp"

namespace drift::hal {

class MujocoRenderer;

struct MujocoRenderStats {
  uint64_t frames = 0;          // frames written to the observation board, every camera
  uint64_t dropped = 0;         // frame instants the render thread had not caught up with
  double mean_render_ms = 0.0;  // per frame (scene update, render, read-back, board write)
};

class MujocoHal final : public RobotHal {
 public:
  MujocoHal(const config::Config& cfg);
  ~MujocoHal() override;
  MujocoHal(const MujocoHal&) = delete;
  MujocoHal& operator=(const MujocoHal&) = delete;

  std::string name() const override { return "mujoco"; }
  HalCapabilities capabilities() const override { return {.damp = true}; }

  Result<void> configure() override;
  Result<void> activate() override;
  Result<void> deactivate() override;

  HalStatus read(RobotState& state) noexcept override;    // RT-safe
  HalStatus write(const Command& cmd) noexcept override;  // RT-safe

  const TruthBoard& truth() const { return truth_board_; }
  MujocoRenderStats renderStats() const;
  // Inspection for tests, benchmarks and drift-mujoco-demo (executor stopped).
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  const SceneIndex& index() const { return ix_; }

 private:
  void applyCommand(const Command& cmd) noexcept;
  void publishTruth() noexcept;

  config::RobotConfig robot_;
  config::MujocoHalConfig cfg_;
  double period_s_;
  uint32_t ticks_per_step_;
  uint32_t n_;
  MjModelPtr model_;
  MjDataPtr data_;
  SceneIndex ix_;
  std::vector<double> q0_;
  std::vector<double> ff_;  // per robot joint, applied feed-forward torque of this tick
  SceneTruth truth_{};
  TruthBoard truth_board_;
  std::unique_ptr<MujocoRenderer> renderer_;
  bool active_ = false;
};

}  // namespace drift::hal
