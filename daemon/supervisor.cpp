#include "daemon/supervisor.hpp"

#include <signal.h>

#include <cinttypes>
#include <cstdio>

#include "base/clock.hpp"
#include "daemon/config_check.hpp"
#include "daemon/config_reload.hpp"
#include "daemon/signal_guard.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

void Supervisor::ackMailbox(uint64_t seq, rt::MailboxResult result) {
  rt::SegmentHeader* h = w_.seg().header();
  // relaxed: published by the release store of the ack below.
  h->mailbox_result.store(static_cast<uint32_t>(result), std::memory_order_relaxed);
  // release: the handled command is cleared before the ack; the next requester CASes it.
  h->mailbox_cmd.store(static_cast<uint32_t>(rt::MailboxCommand::kNone), std::memory_order_release);
  // release: the requester acquire-loads the ack, then reads the result and telemetry.
  h->mailbox_ack.store(seq, std::memory_order_release);
}

void Supervisor::pollPendingReset() {
  if (!reset_pending_) return;
  std::string reason;
  const hal::RecoveryStatus st = w_.hal().recoveryStatus(&reason);
  if (st == hal::RecoveryStatus::kRunning && base::monotonicNs() < reset_deadline_ns_) return;
  rt::SegmentHeader* h = w_.seg().header();
  reset_pending_ = false;
  if (st == hal::RecoveryStatus::kDone) {
    log_.info("reset: HAL '" + w_.hal().name() +
              "' re-ran the bring-up of the faulted motors; clearing fault " +
              rt::toString(w_.exec().fault()) + ", holding the measured position");
    w_.exec().requestReset();
    // release: the requester, polling the result, then sees the executor's reset in telemetry.
    h->mailbox_result.store(static_cast<uint32_t>(rt::MailboxResult::kAccepted),
                            std::memory_order_release);
  } else {
    if (st == hal::RecoveryStatus::kRunning) reason = "HAL recovery did not finish in time";
    log_.warning("reset refused: " + reason);
    // release: pairs with the requester's acquire poll of the result.
    h->mailbox_result.store(static_cast<uint32_t>(rt::MailboxResult::kRefused),
                            std::memory_order_release);
  }
}

void Supervisor::pollMailbox() {
  pollPendingReset();
  rt::SegmentHeader* h = w_.seg().header();
  // acquire: pairs with the requester's release increment (its mailbox_cmd store is visible).
  const uint64_t seq = h->mailbox_seq.load(std::memory_order_acquire);
  // relaxed: only the supervisor writes mailbox_ack.
  if (seq == h->mailbox_ack.load(std::memory_order_relaxed)) {
    // A requester that died between taking the mailbox (CAS of mailbox_cmd) and bumping
    // mailbox_seq would block every later estop/reset: free the mailbox after 2 s.
    // relaxed: a stale-state check only; the CAS below orders against a live requester.
    uint32_t held = h->mailbox_cmd.load(std::memory_order_relaxed);
    const int64_t now = base::monotonicNs();
    if (held == static_cast<uint32_t>(rt::MailboxCommand::kNone)) {
      mailbox_taken_ns_ = 0;
    } else if (mailbox_taken_ns_ == 0) {
      mailbox_taken_ns_ = now;
    } else if (now - mailbox_taken_ns_ > 2'000'000'000LL &&
               h->mailbox_cmd.compare_exchange_strong(
                   held, static_cast<uint32_t>(rt::MailboxCommand::kNone),
                   std::memory_order_acq_rel)) {
      // acq_rel: pairs with the requesters' CAS on mailbox_cmd.
      log_.warning("mailbox held for 2 s without a request (a driftctl died mid-request); freed");
      mailbox_taken_ns_ = 0;
    }
    return;
  }
  mailbox_taken_ns_ = 0;
  // acquire: pairs with the requester's CAS of mailbox_cmd (driftctl, see docs/operations.md).
  const auto cmd = static_cast<rt::MailboxCommand>(h->mailbox_cmd.load(std::memory_order_acquire));
  switch (cmd) {
    case rt::MailboxCommand::kEstop:
      log_.warning("e-stop requested through the mailbox: latching the safe state");
      w_.exec().requestEstop();
      break;
    case rt::MailboxCommand::kReset:
      if (w_.exec().lifecycle() != rt::Lifecycle::kFault) {
        log_.warning(std::string("reset requested through the mailbox refused: the executor is ") +
                     rt::toString(w_.exec().lifecycle()) + ", not in fault");
      } else if (w_.hal().requestRecovery()) {
        // The HAL latched a fault of its own: its faulted parts are brought up again first
        // (tick by tick on the RT thread); the executor resets only once that succeeded.
        log_.info(std::string("reset requested through the mailbox: fault ") +
                  rt::toString(w_.exec().fault()) + "; HAL '" + w_.hal().name() +
                  "' re-runs the bring-up of what faulted");
        // Acknowledged now (an e-stop must never wait behind it) with the result pending;
        // pollPendingReset() stores the outcome.
        reset_pending_ = true;
        reset_deadline_ns_ = base::monotonicNs() + 10'000'000'000LL;
        ackMailbox(seq, rt::MailboxResult::kPending);
        return;
      } else {
        log_.info(std::string("reset requested through the mailbox: clearing fault ") +
                  rt::toString(w_.exec().fault()));
        w_.exec().requestReset();
      }
      break;
    case rt::MailboxCommand::kRecordStart:
    case rt::MailboxCommand::kRecordStop:
      handleRecord(cmd == rt::MailboxCommand::kRecordStart);
      break;
    default:
      log_.warning("ignoring unknown mailbox command " +
                   std::to_string(static_cast<uint32_t>(cmd)));
      break;
  }
  ackMailbox(seq, rt::MailboxResult::kAccepted);
}

void Supervisor::handleRecord(bool start) {
  record::Recorder* rec = w_.recorder();
  if (rec == nullptr) {
    log_.warning(std::string("driftctl record ") + (start ? "start" : "stop") +
                 " refused: recording.enabled is false in " + w_.cfg().file);
    return;
  }
  // Synchronous (a file open or a drain and close, milliseconds): the acknowledgement that
  // follows tells driftctl the status block already shows the outcome.
  auto r = start ? rec->start("driftctl record start") : rec->stop("driftctl record stop");
  if (!r) {
    log_.warning(r.error());
  } else {
    log_.info(std::string("recording: episode ") + (start ? "started: " : "finished: ") +
              r.value());
  }
}

void Supervisor::pollWatchdog(int64_t now) {
  if (now < next_wd_ns_) return;
  next_wd_ns_ = now + wd_period_ns_;
  const uint64_t ticks = w_.seg().telemetry()->ticks.load(std::memory_order_relaxed);
  if (ticks != wd_last_ticks_ && w_.loop()->running()) {
    // Progress since the last check: the executor is alive, so systemd may keep us.
    if (wd_stuck_since_ns_ != 0) {
      log_.warning("executor resumed after " +
                   std::to_string((now - wd_stuck_since_ns_) / 1'000'000) +
                   " ms without a tick; watchdog pings resume");
    }
    wd_stuck_since_ns_ = 0;
    wd_last_ticks_ = ticks;
    notify_.watchdog();
    return;
  }
  if (wd_stuck_since_ns_ == 0) {
    wd_stuck_since_ns_ = now;
    log_.error("executor stalled: tick counter stuck at " + std::to_string(ticks) +
               "; withholding watchdog pings" +
               (notify_.watchdogUsec() > 0 ? " (systemd will restart the service)" : ""));
    notify_.status("STALLED: executor tick counter stuck at " + std::to_string(ticks));
  }
}

void Supervisor::reload() {
  notify_.reloading("reloading " + w_.cfg().file);
  auto loaded = validateAll(opts_.config_path, {opts_.shm_name, opts_.sim_speed});
  if (!loaded) {
    log_.error("SIGHUP: reload failed, keeping the running configuration: " + loaded.error());
    notify_.ready(summary());
    return;
  }
  const ReloadPlan plan = planReload(w_.cfg(), loaded.value());
  applyLive(plan, loaded.value(), w_.cfg());
  log_.setLevel(toLogLevel(w_.cfg().logging.level));
  ++out_.reloads;
  if (plan.applied.empty() && plan.refused.empty()) {
    log_.info("SIGHUP: " + w_.cfg().file + " reloaded, nothing changed");
  } else if (!plan.applied.empty()) {
    log_.info("SIGHUP: reloaded " + joinKeys(plan.applied) + " (logging.level " +
              config::toString(w_.cfg().logging.level) + ", telemetry.status_period_s " +
              std::to_string(w_.cfg().telemetry.status_period_s) + ")");
  }
  if (!plan.refused.empty()) {
    log_.warning("SIGHUP: refused to reload " + joinKeys(plan.refused) +
                 ": not live in a running executor (restart driftd to apply); the running "
                 "values stay in force");
  }
  notify_.ready(summary());
}

std::string Supervisor::summary() const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(w_.seg());
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%s%s%s | %.0f Hz | late p99 %.0f us | adopted %" PRIu64 " | underruns %" PRIu64
                " | overruns %" PRIu64 " | faults %" PRIu64,
                rt::toString(s.lifecycle), s.fault == rt::FaultCode::kNone ? "" : " ",
                s.fault == rt::FaultCode::kNone ? "" : rt::toString(s.fault), s.motor_hz,
                s.lateness.p99_us, s.adopted, s.underruns, s.overruns, s.faults);
  return buf;
}

void Supervisor::printStatus(double elapsed_s) {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(w_.seg());
  const uint64_t dt = s.ticks - last_ticks_;
  last_ticks_ = s.ticks;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "\r[%6.1fs] %-6s %5" PRIu64
                " ticks/s  late p99 %4.0f us max %5.0f us  adopted %" PRIu64 "  underruns %" PRIu64
                "  overruns %" PRIu64 "  faults %" PRIu64 " %s   ",
                elapsed_s, rt::toString(s.lifecycle),
                static_cast<uint64_t>(static_cast<double>(dt) / w_.cfg().telemetry.status_period_s),
                s.lateness.p99_us, s.lateness.max_us, s.adopted, s.underruns, s.overruns, s.faults,
                s.fault == rt::FaultCode::kNone ? "" : rt::toString(s.fault));
  std::string line = buf;
  if (s.governor.mode != rt::GovernorMode::kReleased) {
    line += " governor " + std::string(rt::toString(s.governor.mode)) + " (" +
            rt::governorTriggerName(s.governor.last_trigger) + ", delay " +
            std::to_string(s.governor.last_excess_delay) + ")  ";
  }
  if (const std::string hal = rt::halAnomalies(s.hal, 3); !hal.empty()) {
    line += " hal: " + hal + "   ";
  }
  if (const std::string why = w_.visionRefusal(); !why.empty()) {
    line += " no request: " + why + "   ";
  }
  log_.raw(line);
}

SupervisorOutcome Supervisor::run() {
  const sigset_t set = supervisorSignals(true);
  const int64_t t0 = base::monotonicNs();
  auto statusPeriodNs = [this] {
    return static_cast<int64_t>(w_.cfg().telemetry.status_period_s * 1e9);
  };
  int64_t next_status = t0 + statusPeriodNs();
  // Check progress (and ping) at a quarter of systemd's watchdog period; without a watchdog,
  // still detect and log a stalled executor within 250 ms.
  wd_period_ns_ = notify_.watchdogUsec() > 0
                      ? static_cast<int64_t>(notify_.watchdogUsec()) * 1000 / 4
                      : 250'000'000LL;
  wd_last_ticks_ = 0;
  next_wd_ns_ = t0;
  seen_lifecycle_ = w_.exec().lifecycle();
  notify_.ready(summary());
  log_.info("ready" + std::string(notify_.enabled() ? " (READY=1 sent to systemd" : "") +
            (notify_.watchdogUsec() > 0
                 ? ", watchdog " + std::to_string(notify_.watchdogUsec() / 1000) + " ms)"
                 : std::string(notify_.enabled() ? ")" : "")));
  // Stop conditions of simulated time are checked every 2 ms (a faster-than-real-time run
  // would otherwise overshoot them by up to 20 ms of wall time).
  const bool sim_stops = opts_.sim_duration_s > 0.0 || opts_.stop_on_success_s > 0.0;
  const timespec wait{0, sim_stops ? 2'000'000 : 20'000'000};
  while (true) {
    const int sig = sigtimedwait(&set, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM) {
      log_.info(std::string("received ") + signalName(sig) + ": stopping safely");
      out_.stop_reason = "signal";
      break;
    }
    if (sim_stops) {
      if (const char* why = simStopReason(); why != nullptr) {
        out_.stop_reason = why;
        break;
      }
    }
    if (sig == SIGHUP) reload();
    pollMailbox();
    // relaxed: a liveness counter for observers, no ordering needed.
    w_.seg().header()->daemon_heartbeat.fetch_add(1, std::memory_order_relaxed);
    const int64_t now = base::monotonicNs();
    w_.beat(now);
    const double elapsed = static_cast<double>(now - t0) / 1e9;
    if (opts_.test_hang_after_s > 0.0 && !hang_injected_ && elapsed >= opts_.test_hang_after_s) {
      hang_injected_ = true;
      log_.warning("TEST ONLY (--test-hang-executor-after): freezing the executor loop");
      w_.loop()->setHangForTest(true);
    }
    pollWatchdog(now);
    const rt::Lifecycle lc = w_.exec().lifecycle();
    if (lc != seen_lifecycle_) {
      // The transition itself was logged from the RT ring; export it to systemd now.
      seen_lifecycle_ = lc;
      notify_.status(summary());
    }
    if (now >= next_status) {
      if (opts_.status_line) printStatus(elapsed);
      if (wd_stuck_since_ns_ == 0) notify_.status(summary());
      next_status = now + statusPeriodNs();
    }
    if (opts_.duration_s > 0.0 && elapsed >= opts_.duration_s) {
      log_.info("duration reached: stopping safely");
      out_.stop_reason = "duration";
      break;
    }
    if (!w_.loop()->running()) {
      log_.error("the executor thread stopped unexpectedly");
      out_.stop_reason = "executor_stopped";
      break;
    }
  }
  // relaxed: a progress counter, read once.
  out_.sim_time_s =
      static_cast<double>(w_.seg().telemetry()->ticks.load(std::memory_order_relaxed)) /
      w_.cfg().rates.motorHz();
  out_.elapsed_s = static_cast<double>(base::monotonicNs() - t0) / 1e9;
  safeStop();
  return out_;
}

const char* Supervisor::simStopReason() {
  // relaxed: a progress counter.
  const auto ticks = w_.seg().telemetry()->ticks.load(std::memory_order_relaxed);
  const double sim_s = static_cast<double>(ticks) / w_.cfg().rates.motorHz();
  char buf[96];
  if (opts_.sim_duration_s > 0.0 &&
      (w_.loop()->simStopReached() || sim_s >= opts_.sim_duration_s)) {
    std::snprintf(buf, sizeof buf, "simulated duration reached (%.3f s): stopping safely", sim_s);
    log_.info(buf);
    return "sim_duration";
  }
  if (opts_.stop_on_success_s > 0.0) {
    const double held = w_.successHeldS();
    if (held >= opts_.stop_on_success_s) {
      std::snprintf(buf, sizeof buf, "task success held for %.3f s (at %.3f s): stopping safely",
                    held, sim_s);
      log_.info(buf);
      return "success";
    }
  }
  return nullptr;
}

void Supervisor::safeStop() {
  rt::RtLoop* loop = w_.loop();
  if (loop != nullptr && loop->running()) {
    notify_.stopping("stopping: decelerating to the safe state");
  }
  w_.stopSources();
  if (loop != nullptr && loop->running()) {
    // The safe stop always runs to its end (or its bound): further SIGTERM/SIGINT are only
    // counted and logged here, never allowed to cut it short. SIGKILL is the only way out.
    w_.exec().requestSafeStop();
    const sigset_t set = supervisorSignals(false);
    const double bound_s = w_.cfg().executor.decelerate_time_s + 1.0;
    const int64_t until = base::monotonicNs() + static_cast<int64_t>(bound_s * 1e9);
    const timespec wait{0, 2'000'000};
    while (!w_.exec().safeStopped() && loop->running() && base::monotonicNs() < until) {
      const int sig = sigtimedwait(&set, nullptr, &wait);
      if (sig == SIGINT || sig == SIGTERM) {
        ++out_.signals_during_shutdown;
        log_.warning(std::string(signalName(sig)) +
                     " during shutdown: the safe stop continues (it is bounded by " +
                     std::to_string(bound_s) + " s; SIGKILL skips it)");
      }
    }
    const config::ExecutorConfig& ec = w_.cfg().executor;
    if (w_.exec().safeStopped() && ec.stop_mode == config::StopMode::kHoldThenDamp &&
        ec.stop_hold_s > 0.0) {
      // The executor keeps holding the stopped position (stiff) while we wait; only then the
      // HAL deactivation damps and switches the motors off.
      char held[64];
      std::snprintf(held, sizeof held, "%.1f s", ec.stop_hold_s);
      log_.info(std::string("safe stop: holding the stopped position for ") + held +
                " (executor.stop_mode: hold_then_damp), then damping");
      notify_.stopping(std::string("stopping: holding for ") + held);
      const int64_t hold_until = base::monotonicNs() + static_cast<int64_t>(ec.stop_hold_s * 1e9);
      while (loop->running() && base::monotonicNs() < hold_until) {
        const int sig = sigtimedwait(&set, nullptr, &wait);
        if (sig == SIGINT || sig == SIGTERM) {
          ++out_.signals_during_shutdown;
          log_.warning(std::string(signalName(sig)) +
                       " during the stop hold: it continues (SIGKILL skips it)");
        }
      }
    }
    out_.safe_stop_reached = loop->stop(0.0);
    if (out_.safe_stop_reached) {
      log_.info("safe state reached: the robot holds still");
    } else {
      log_.error("the safe state was not reached within " + std::to_string(bound_s) + " s");
    }
  }
  if (record::Recorder* rec = w_.recorder(); rec != nullptr && rec->status().episode != 0) {
    if (auto r = rec->stop("driftd stopping"); r)
      log_.info("recording: episode finished: " + r.value());
  }
  w_.releaseLoop();
  w_.deactivateHal();
}

}  // namespace drift::daemon
