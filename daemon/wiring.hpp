#pragma once
// Wiring: the objects of one driftd instance, built in dependency order and torn down in
// reverse: config -> shm segment -> HAL -> chunk source (+ vision) -> executor -> RT loop.
// It knows nothing of signals, systemd or the report; the Supervisor drives it.
//
// Thread contract: every member from the thread that owns it (the supervisor thread).

#include <memory>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "daemon/dds_telemetry_bridge.hpp"
#include "daemon/log_sink.hpp"
#include "hal/robot_hal.hpp"
#include "policy/features/board_features.hpp"
#include "policy/features/mujoco_features.hpp"
#include "policy/source/chunk_source.hpp"
#include "record/recorder.hpp"
#include "rt/executor.hpp"
#include "rt/hal_counter_export.hpp"
#include "rt/log_ring.hpp"
#include "rt/rt_loop.hpp"
#include "rt/shm_segment.hpp"
#include "rt/sim_lockstep.hpp"

namespace drift::daemon {

class Wiring {
 public:
  // `log` and `ring` outlive the Wiring (the executor writes `ring`, `log` drains it).
  Wiring(LogSink& log, rt::LogRing& ring) : log_(log), ring_(ring) {}
  ~Wiring();
  Wiring(const Wiring&) = delete;
  Wiring& operator=(const Wiring&) = delete;

  // Builds everything for `cfg` (already loaded, overrides applied); nothing moves yet.
  Result<void> build(config::Config cfg);
  // Activates the HAL, starts the executor's loop, waits for its first tick (the first state
  // from the HAL is on the StateBoard), then starts the chunk source.
  Result<void> activate();
  // driftd --sim-duration (before activate()): the RT loop requests the safe stop itself at
  // that simulated time.
  void setSimDuration(double s) { sim_duration_s_ = s; }
  // Stops the chunk source (its threads joined).
  void stopSources();
  // Deactivates the HAL after the loop stopped; logs the lifecycle transition.
  void deactivateHal();
  // Drops the RT loop (after it stopped).
  void releaseLoop() { loop_.reset(); }

  // Once per supervisor wake-up: observation board heartbeat, the HAL counters into shm
  // (recoveries logged); DDS telemetry has its own thread.
  void beat(int64_t now_ns);
  // Why the vision parts refused the last feature request ("" if none or no vision).
  std::string visionRefusal() const;
  // hal.type mujoco: task success, contact counters and render statistics (null otherwise).
  nlohmann::ordered_json mujocoReport() const;
  // hal.type mujoco: simulated seconds the success detector has held without interruption
  // (0 while it does not, or with another HAL).
  double successHeldS() const;

  config::Config& cfg() { return cfg_; }
  const config::Config& cfg() const { return cfg_; }
  rt::ShmSegment& seg() { return *seg_; }
  const rt::ShmSegment& seg() const { return *seg_; }
  rt::Executor& exec() { return *exec_; }
  rt::RtLoop* loop() { return loop_.get(); }
  const hal::RobotHal& hal() const { return *hal_; }
  hal::RobotHal& hal() { return *hal_; }
  const policy::ChunkSource& source() const { return *source_; }
  const policy::BoardFeatures* vision() const { return vision_.get(); }
  const DdsTelemetryBridge* ddsTelemetry() const { return dds_telemetry_.get(); }
  // The recorder (recording.enabled), or null.
  record::Recorder* recorder() { return recorder_.get(); }
  const record::Recorder* recorder() const { return recorder_.get(); }
  const rt::RtEnvironment& env() const { return env_; }
  const rt::RtLoopReport& rtReport() const { return rt_report_; }
  bool memoryLocked() const { return memory_locked_; }

 private:
  // The boards that drift-vision (docs/vision.md) writes, and the worker's FeatureProvider on
  // them; driftd runs no camera, encoder or bridge.
  Result<void> buildVision();
  void wireRecorderInputs();  // camera board and chunk provenance into the recorder
  Result<void> applyRtSettings();
  void exportHalCounters(int64_t now_ns);

  LogSink& log_;
  rt::LogRing& ring_;
  config::Config cfg_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<hal::RobotHal> hal_;
  // inject_latency sim_steps: the worker <-> loop handshake; declared before both, so it
  // outlives them.
  std::unique_ptr<rt::SimLockstep> lockstep_;
  std::unique_ptr<policy::ChunkSource> source_;
  std::unique_ptr<policy::BoardFeatures> vision_;            // camera feature sources only
  std::unique_ptr<policy::MujocoFeatures> mujoco_features_;  // policy.features.source mujoco
  std::unique_ptr<DdsTelemetryBridge> dds_telemetry_;        // telemetry.dds only
  // Before exec_/loop_: destroyed after them, so the RT thread never calls a dead observer.
  std::unique_ptr<record::Recorder> recorder_;  // recording.enabled only
  std::unique_ptr<rt::Executor> exec_;
  std::unique_ptr<rt::RtLoop> loop_;
  rt::HalCounterExport hal_counters_;  // the HAL's counters -> shm telemetry (this thread)
  rt::RtEnvironment env_;
  rt::RtLoopReport rt_report_;
  bool memory_locked_ = false;
  bool hal_active_ = false;
  double sim_duration_s_ = 0.0;
};

}  // namespace drift::daemon
