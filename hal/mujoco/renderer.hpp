#pragma once
// MujocoRenderer: the MuJoCo HAL's cameras. The RT thread posts a snapshot of the simulation
// (qpos, the robot joints, the tick) at each frame instant of any camera — simulated time,
// hal.mujoco.cameras[].fps — and a non-RT render thread draws every camera due at that instant
// (EGL surfaceless + FrameRenderer) and writes the frames with the snapshot's robot state into
// the observation board (vision/boards), where policies and backbones read camera frames from
// drift-vision on real robots. So a frame and its paired state are of one instant, whatever the
// render cost; a snapshot the render thread has not taken before the next one arrives is
// replaced (latest wins) and counted as dropped: rendering can never slow the RT loop.
//
// Thread contract: create/start/stop from the owner thread; postFromRT() from the RT thread
// only; stats() from any thread.

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/mujoco/mujoco_hal.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift::hal {

class MujocoRenderer {
 public:
  static Result<std::unique_ptr<MujocoRenderer>> create(const mjModel* m,
                                                        const config::MujocoHalConfig& cfg,
                                                        uint32_t joints, double period_s,
                                                        uint32_t ticks_per_step);
  ~MujocoRenderer();
  MujocoRenderer(const MujocoRenderer&) = delete;
  MujocoRenderer& operator=(const MujocoRenderer&) = delete;

  // Opens the observation board (driftd's vision wiring may have created it) or creates it,
  // starts the render thread and waits until its EGL context and renderer exist.
  Result<void> start();
  void stop();
  // RT-safe: after every tick; copies a snapshot only at a frame instant.
  void postFromRT(const mjData* d, uint64_t tick, const double* q) noexcept;
  MujocoRenderStats stats() const;
  const vision::ObservationBoard* board() const { return board_ ? &*board_ : nullptr; }

 private:
  MujocoRenderer(const mjModel* m, config::MujocoHalConfig cfg, uint32_t joints, double period_s,
                 uint32_t ticks_per_step);
  void run();
  bool takeSnapshot(std::vector<double>& out, uint64_t& seq) const noexcept;

  const mjModel* model_;  // the HAL's; read by the render thread only in create()/start()
  config::MujocoHalConfig cfg_;
  uint32_t joints_;
  uint32_t ticks_per_step_;
  int nq_;
  std::vector<uint64_t> frame_ticks_;  // per camera: ticks between frames
  std::vector<uint64_t> next_tick_;    // per camera: next frame instant (RT thread only)
  // Snapshot layout (doubles): tick, stamp_ns, due-camera mask, q[joints], qpos[nq].
  size_t snap_len_;
  std::vector<double> staging_;  // RT thread only
  // snap_gen_: word seqlock generation of snap_words_ (odd while written; release/acquire).
  std::atomic<uint64_t> snap_gen_{0};
  std::unique_ptr<std::atomic<uint64_t>[]> snap_words_;
  // taken_gen_: the generation the render thread took last; relaxed (drop counting only).
  std::atomic<uint64_t> taken_gen_{0};
  std::optional<vision::ObservationBoard> board_;
  std::thread thread_;
  // stop_: release by stop(), acquire by the render thread each wake-up.
  std::atomic<bool> stop_{false};
  // ready_: 1 ok / -1 failed, release by the render thread after setup, acquire by start().
  std::atomic<int> ready_{0};
  std::string setup_error_;  // written before ready_ = -1
  // Relaxed counters for stats().
  std::atomic<uint64_t> frames_{0};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> render_ns_{0};
};

}  // namespace drift::hal
