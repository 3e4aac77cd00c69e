#include "daemon/app.hpp"

#include "daemon/config_check.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

App::~App() {
  // A start-up that failed after the executor started (a source that did not start): the
  // robot still gets the safe stop before the HAL goes away.
  if (!ran_ && wiring_ && wiring_->loop() != nullptr && wiring_->loop()->running()) {
    Supervisor(supervisorOptions(), *wiring_, log_, notify_).safeStop();
  }
  wiring_.reset();
  log_.stopDrain();
}

SupervisorOptions App::supervisorOptions() const {
  return SupervisorOptions{opts_.config_path,    opts_.shm_name,          opts_.duration_s,
                           opts_.status_line,    opts_.test_hang_after_s, opts_.sim_speed,
                           opts_.sim_duration_s, opts_.stop_on_success_s};
}

Result<void> App::configure() {
  if (!opts_.report_json.empty()) {
    // At start-up, not after the whole run: a report that cannot be written is a usage error.
    auto r = ReportWriter::open(opts_.report_json);
    if (!r) return makeError(r.error());
    report_.emplace(std::move(r.value()));
  }
  // The same checks as --check-config and the SIGHUP reload (daemon/config_check.hpp).
  auto cfg = validateAll(opts_.config_path, {opts_.shm_name, opts_.sim_speed});
  if (!cfg) return makeError(cfg.error());
  const std::string& hal = cfg->hal.type;
  if ((opts_.sim_duration_s > 0.0 || opts_.stop_on_success_s > 0.0) && hal != "sim" &&
      hal != "mujoco") {
    return makeError("--sim-duration / --stop-on-success: hal.type '" + hal +
                     "' runs in real time (only sim and mujoco have simulated time)");
  }
  if (opts_.stop_on_success_s > 0.0 && hal != "mujoco") {
    return makeError(
        "--stop-on-success: the success detector is the MuJoCo scene's; hal.type is '" + hal + "'");
  }
  log_.setLevel(toLogLevel(cfg->logging.level));
  wiring_.emplace(log_, ring_);
  wiring_->setSimDuration(opts_.sim_duration_s);
  return wiring_->build(std::move(cfg.value()));
}

Result<void> App::activate() {
  return wiring_->activate();
}

int App::run() {
  ran_ = true;
  Supervisor sup(supervisorOptions(), *wiring_, log_, notify_);
  const SupervisorOutcome out = sup.run();
  log_.stopDrain();
  // 3: a fault was latched during the run, even when the safe stop was reached afterwards
  // (docs/operations.md "Exit status"); 1 wins when the safe state itself was not reached.
  const bool faulted = rt::snapshotTelemetry(wiring_->seg()).faults > 0;
  int code = !out.safe_stop_reached ? 1 : (faulted ? kExitFaultLatched : 0);
  if (report_) {
    if (auto r = report_->write(*wiring_, out, notify_, log_, ring_); !r) {
      log_.error(r.error());
      code = 1;
    } else {
      log_.info("report written to " + report_->path());
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(wiring_->seg());
  log_.info("done: " + std::to_string(s.ticks) + " ticks, " + std::to_string(s.adopted) +
            " chunks adopted, " + std::to_string(s.underruns) + " underruns, " +
            std::to_string(s.overruns) + " overruns, " + std::to_string(s.faults) +
            " faults, lateness p99 " + std::to_string(static_cast<int>(s.lateness.p99_us)) +
            " us, exit " + std::to_string(code));
  return code;
}

}  // namespace drift::daemon
