#pragma once
// App: one driftd instance, composed of three parts with one job each:
//   Wiring        builds and owns the objects (segment, HAL, chunk source, executor, loop)
//   Supervisor    the main thread's loop (signals, mailbox, watchdog, status, reload, stop)
//   ReportWriter  the --report-json file (checked at start-up, written at exit)
// main() stays thin: parse the command line, configure(), activate(), run().
//
// Lifecycle (logged and exported in shm telemetry and the systemd STATUS=):
//   unconfigured -configure()-> inactive -activate()-> active -fault-> fault -reset-> active
//   and on SIGTERM/SIGINT: safe stop (decelerate, hold) -> HAL deactivate -> inactive -> exit.
// Thread contract: every member from the main thread, which must have SIGINT/SIGTERM/SIGHUP
// blocked (signal_guard.hpp; driftd_main.cpp blocks them before main()).

#include <optional>
#include <string>

#include "daemon/log_sink.hpp"
#include "daemon/notifier.hpp"
#include "daemon/report_writer.hpp"
#include "daemon/supervisor.hpp"
#include "daemon/wiring.hpp"
#include "rt/log_ring.hpp"

namespace drift::daemon {

struct AppOptions {
  std::string config_path;
  double duration_s = 0.0;         // 0 = until SIGINT/SIGTERM
  std::string report_json;         // written at exit if not empty
  bool status_line = false;        // one-line status each status period (on a terminal)
  std::string shm_name;            // overrides queue.shm_name if not empty
  double test_hang_after_s = 0.0;  // see SupervisorOptions
  double sim_speed = 1.0;          // --sim-speed: rates.sim_speed (sim and mujoco HALs)
  double sim_duration_s = 0.0;     // --sim-duration: simulated seconds (0 = off)
  double stop_on_success_s = 0.0;  // --stop-on-success: success held this long (0 = off)
};

// driftd exit status: 0 safe stop reached with no fault, 1 error / safe state not reached,
// 2 usage, 3 a fault was latched during the run (docs/operations.md).
inline constexpr int kExitFaultLatched = 3;

class App {
 public:
  explicit App(AppOptions opts) : opts_(std::move(opts)) {}
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Checks the report path, loads the config and builds everything; nothing moves yet.
  Result<void> configure();
  // Activates the HAL, starts the executor and the chunk source, waits for the first tick.
  Result<void> activate();
  // Supervises until the end, stops safely, writes the report. Returns the process exit code
  // (0 only if the safe state was reached and the report, if asked for, was written).
  int run();

 private:
  SupervisorOptions supervisorOptions() const;

  AppOptions opts_;
  bool ran_ = false;
  LogSink log_;
  rt::LogRing ring_;  // executor -> log_ (RT-safe records); outlives wiring_
  Notifier notify_;
  std::optional<ReportWriter> report_;
  // Declared last: destroyed first, so the loop and the HAL stop while the log still drains.
  std::optional<Wiring> wiring_;
};

}  // namespace drift::daemon
