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

void Supervisor::pollMailbox() {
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
      } else {
        log_.info(std::string("reset requested through the mailbox: clearing fault ") +
                  rt::toString(w_.exec().fault()));
        w_.exec().requestReset();
      }
      break;
    default:
      log_.warning("ignoring unknown mailbox command " +
                   std::to_string(static_cast<uint32_t>(cmd)));
      break;
  }
  // release: the handled command is cleared before the ack; the next requester CASes it.
  h->mailbox_cmd.store(static_cast<uint32_t>(rt::MailboxCommand::kNone), std::memory_order_release);
  // release: the requester acquire-loads the ack, then reads the effect in telemetry.
  h->mailbox_ack.store(seq, std::memory_order_release);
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
  const timespec wait{0, 20'000'000};
  while (true) {
    const int sig = sigtimedwait(&set, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM) {
      log_.info(std::string("received ") + signalName(sig) + ": stopping safely");
      break;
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
      break;
    }
    if (!w_.loop()->running()) {
      log_.error("the executor thread stopped unexpectedly");
      break;
    }
  }
  out_.elapsed_s = static_cast<double>(base::monotonicNs() - t0) / 1e9;
  safeStop();
  return out_;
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
    out_.safe_stop_reached = loop->stop(0.0);
    if (out_.safe_stop_reached) {
      log_.info("safe state reached: the robot holds still");
    } else {
      log_.error("the safe state was not reached within " + std::to_string(bound_s) + " s");
    }
  }
  w_.releaseLoop();
  w_.deactivateHal();
}

}  // namespace drift::daemon
