#pragma once
// App: the wiring of one driftd instance (config -> shm segment -> HAL -> executor -> RT loop ->
// chunk source), its supervision loop (signals, mailbox, watchdog, status line, duration, SIGHUP
// reload) and the final report. main() stays thin.
//
// Lifecycle (logged and exported in shm telemetry and the systemd STATUS=):
//   unconfigured -configure()-> inactive -activate()-> active -fault-> fault -reset-> active
//   and on SIGTERM/SIGINT: safe stop (decelerate, hold) -> HAL deactivate -> inactive -> exit.
// Thread contract: every member from the thread that owns the App (the supervisor), which must
// have SIGINT/SIGTERM/SIGHUP blocked (driftd_main.cpp blocks them in every thread).

#include <memory>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "daemon/dds_telemetry_bridge.hpp"
#include "daemon/log_sink.hpp"
#include "daemon/notifier.hpp"
#include "hal/robot_hal.hpp"
#include "policy/features/board_features.hpp"
#include "policy/source/trajectory_source.hpp"
#include "policy/worker/inference_worker.hpp"
#include "rt/executor.hpp"
#include "rt/log_ring.hpp"
#include "rt/rt_loop.hpp"
#include "rt/shm_segment.hpp"

namespace drift::daemon {

struct AppOptions {
  std::string config_path;
  double duration_s = 0.0;   // 0 = until SIGINT/SIGTERM
  std::string report_json;   // written at exit if not empty
  bool status_line = false;  // one-line status each status period (on a terminal)
  std::string shm_name;      // overrides queue.shm_name if not empty
  // TEST ONLY (hidden --test-hang-executor-after): freeze the executor's loop after this many
  // seconds (RtLoop::setHangForTest) to prove the watchdog stops pinging. 0 = never.
  double test_hang_after_s = 0.0;
};

class App {
 public:
  explicit App(AppOptions opts) : opts_(std::move(opts)) {}
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Loads and validates everything; nothing moves yet.
  Result<void> configure();
  // Activates the HAL, starts the executor and the chunk source, and waits for the first tick
  // (the first state read from the HAL is on the StateBoard).
  Result<void> activate();
  // Tells systemd READY=1, then supervises until the duration ends or SIGINT/SIGTERM arrives.
  // Returns the process exit code (0 only if the safe state was reached).
  int run();

 private:
  void shutdown();
  void pollMailbox();
  void pollWatchdog(int64_t now);
  void reload();
  void printStatus(double elapsed_s);
  std::string summary() const;
  Result<void> writeReport(double elapsed_s) const;

  AppOptions opts_;
  config::Config cfg_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<hal::RobotHal> hal_;
  std::unique_ptr<rt::Executor> exec_;
  std::unique_ptr<rt::RtLoop> loop_;
  std::unique_ptr<policy::TrajectorySource> traj_;
  std::unique_ptr<policy::InferenceWorker> worker_;
  // Camera feature sources only: the boards drift-vision (or a backbone) writes.
  std::unique_ptr<policy::BoardFeatures> vision_;
  std::unique_ptr<DdsTelemetryBridge> dds_telemetry_;  // hal.type dds only
  rt::RtEnvironment env_;
  rt::RtLoopReport rt_report_;
  bool memory_locked_ = false;
  bool hal_active_ = false;
  bool safe_stop_reached_ = false;
  bool shut_down_ = false;
  uint64_t last_ticks_ = 0;

  LogSink log_;
  rt::LogRing ring_;  // executor -> log_ (RT-safe records)
  Notifier notify_;
  int64_t wd_period_ns_ = 0;  // how often the supervisor checks progress (and pings)
  int64_t next_wd_ns_ = 0;
  uint64_t wd_last_ticks_ = 0;     // tick counter at the last check
  int64_t wd_stuck_since_ns_ = 0;  // 0 = the executor is making progress
  bool hang_injected_ = false;
  int64_t mailbox_taken_ns_ = 0;  // when a mailbox_cmd without a request was first seen
  uint32_t reloads_ = 0;
  uint32_t shutdown_signals_ = 0;  // SIGTERM/SIGINT received while the safe stop ran
  rt::Lifecycle seen_lifecycle_ = rt::Lifecycle::kUnconfigured;
};

}  // namespace drift::daemon
