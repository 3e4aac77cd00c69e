#pragma once
// App: the wiring of one driftd instance (config -> shm segment -> HAL -> executor -> RT loop ->
// chunk source), its supervision loop (signals, mailbox, status line, duration) and the final
// report. main() stays thin.

#include <memory>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "hal/robot_hal.hpp"
#include "policy/source/trajectory_source.hpp"
#include "policy/worker/inference_worker.hpp"
#include "rt/executor.hpp"
#include "rt/rt_loop.hpp"
#include "rt/shm_segment.hpp"

namespace drift::daemon {

struct AppOptions {
  std::string config_path;
  double duration_s = 0.0;   // 0 = until SIGINT/SIGTERM
  std::string report_json;   // written at exit if not empty
  bool status_line = false;  // one-line status each status period (on a terminal)
  std::string shm_name;      // overrides queue.shm_name if not empty
};

class App {
 public:
  explicit App(AppOptions opts) : opts_(std::move(opts)) {}
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Loads and validates everything; nothing moves yet.
  Result<void> configure();
  // Activates the HAL, starts the executor and the chunk source.
  Result<void> activate();
  // Supervises until the duration ends or a signal arrives; SIGINT/SIGTERM block-waited.
  // Returns the process exit code.
  int run();

 private:
  void shutdown();
  void pollMailbox();
  void printStatus(double elapsed_s);
  Result<void> writeReport(double elapsed_s) const;

  AppOptions opts_;
  config::Config cfg_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<hal::RobotHal> hal_;
  std::unique_ptr<rt::Executor> exec_;
  std::unique_ptr<rt::RtLoop> loop_;
  std::unique_ptr<policy::TrajectorySource> traj_;
  std::unique_ptr<policy::InferenceWorker> worker_;
  rt::RtEnvironment env_;
  rt::RtLoopReport rt_report_;
  bool memory_locked_ = false;
  bool hal_active_ = false;
  bool safe_stop_reached_ = false;
  uint64_t last_ticks_ = 0;
};

}  // namespace drift::daemon
