#pragma once
// Supervisor: the main thread's loop over a running Wiring. Takes SIGINT/SIGTERM/SIGHUP
// synchronously (sigtimedwait; they are blocked in every thread, see signal_guard.hpp), serves
// the shm mailbox (estop/reset), watches the executor's progress for the systemd watchdog,
// exports the lifecycle and a summary to systemd (STATUS=), prints the terminal status line,
// ends the run after --duration, reloads the live keys on SIGHUP, and runs the bounded safe
// stop that no further SIGTERM can cut short.
//
// Thread contract: every member from the main thread, which blocks the supervisor signals.

#include <cstdint>
#include <string>

#include "daemon/log_sink.hpp"
#include "daemon/notifier.hpp"
#include "daemon/wiring.hpp"

namespace drift::daemon {

struct SupervisorOptions {
  std::string config_path;   // re-read on SIGHUP
  std::string shm_name;      // the --shm-name override, re-applied on reload
  double duration_s = 0.0;   // 0 = until SIGINT/SIGTERM
  bool status_line = false;  // one-line status each status period
  // TEST ONLY (hidden --test-hang-executor-after): freeze the executor's loop after this many
  // seconds (RtLoop::setHangForTest) to prove the watchdog stops pinging. 0 = never.
  double test_hang_after_s = 0.0;
  double sim_speed = 1.0;  // the --sim-speed override, re-applied on reload
  // Episode stop conditions in simulated time (hal.type sim and mujoco; 0 = off):
  // --sim-duration (ticks x motor period) and --stop-on-success (the MuJoCo success detector
  // has held this long).
  double sim_duration_s = 0.0;
  double stop_on_success_s = 0.0;
};

// What the run did, for the report and the exit code.
struct SupervisorOutcome {
  double elapsed_s = 0.0;
  bool safe_stop_reached = false;
  uint32_t reloads = 0;
  uint32_t signals_during_shutdown = 0;  // SIGTERM/SIGINT received while the safe stop ran
  // What ended the run: "signal", "duration", "sim_duration", "success", "executor_stopped".
  std::string stop_reason;
  double sim_time_s = 0.0;  // simulated time when the stop began (ticks x motor period)
};

class Supervisor {
 public:
  Supervisor(SupervisorOptions opts, Wiring& w, LogSink& log, Notifier& notify)
      : opts_(std::move(opts)), w_(w), log_(log), notify_(notify) {}

  // READY=1, then supervises until the duration ends, SIGINT/SIGTERM arrives or the executor
  // thread ends; then the safe stop and the HAL deactivation.
  SupervisorOutcome run();
  // The one-line summary also sent to systemd as STATUS=.
  std::string summary() const;
  // Stops the sources, runs the bounded safe stop (further SIGTERM/SIGINT only counted),
  // drops the loop and deactivates the HAL. run() ends with it; also for a start-up that
  // failed after the executor started.
  void safeStop();

 private:
  void pollMailbox();
  // The outcome of a reset whose HAL recovery runs (mailbox_result kPending until then).
  void pollPendingReset();
  void ackMailbox(uint64_t seq, rt::MailboxResult result);
  void handleRecord(bool start);  // driftctl record start|stop
  void pollWatchdog(int64_t now);
  // The episode stop conditions of simulated time: the reason, or "" to go on.
  const char* simStopReason();
  void reload();
  void printStatus(double elapsed_s);

  SupervisorOptions opts_;
  Wiring& w_;
  LogSink& log_;
  Notifier& notify_;
  SupervisorOutcome out_;
  uint64_t last_ticks_ = 0;
  int64_t wd_period_ns_ = 0;  // how often progress is checked (and systemd pinged)
  int64_t next_wd_ns_ = 0;
  uint64_t wd_last_ticks_ = 0;     // tick counter at the last check
  int64_t wd_stuck_since_ns_ = 0;  // 0 = the executor is making progress
  bool hang_injected_ = false;
  int64_t mailbox_taken_ns_ = 0;
  bool reset_pending_ = false;     // a reset waits for the HAL's recovery (pollPendingReset)
  int64_t reset_deadline_ns_ = 0;  // when a mailbox_cmd without a request was first seen
  rt::Lifecycle seen_lifecycle_ = rt::Lifecycle::kInactive;
};

}  // namespace drift::daemon
