#include "daemon/app.hpp"

#include <signal.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>

#include "daemon/config_check.hpp"
#include "daemon/config_reload.hpp"
#include "hal/hal_factory.hpp"
#include "policy/head/isa.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

namespace {

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += c;
    }
  }
  return o;
}

sigset_t shutdownSignals(bool with_hup) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  if (with_hup) sigaddset(&set, SIGHUP);
  return set;
}

const char* signalName(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
}

}  // namespace

App::~App() {
  shutdown();
}

Result<void> App::configure() {
  auto cfg = validateAll(opts_.config_path, {opts_.shm_name});
  if (!cfg) return makeError(cfg.error());
  cfg_ = std::move(cfg.value());
  log_.setLevel(toLogLevel(cfg_.logging.level));

  env_ = rt::probeRtEnvironment();
  log_.info(env_.describe());
  // The release binary is baseline x86-64; which GEMM kernels the head and encoder run on
  // this CPU is decided at run time (policy/head/isa.hpp, DRIFT_ISA overrides).
  log_.info("policy head kernels: " + policy::describeIsa());
  if (cfg_.rt.enforce && !env_.preempt_rt) {
    log_.warning("rt.enforce is set but the kernel is not PREEMPT_RT; latency is best effort");
  }
  if (cfg_.rt.lock_memory) {
    auto r = rt::lockMemory();
    memory_locked_ = r.ok();
    if (!r) {
      if (cfg_.rt.enforce) return makeError(r.error());
      log_.warning(r.error());
    }
  }
  if (!cfg_.rt.nonrt_cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cfg_.rt.nonrt_cpus)
      CPU_SET(c, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
      auto e = errnoError("cannot pin non-RT threads to rt.nonrt_cpus");
      if (cfg_.rt.enforce) return e;
      log_.warning(e.message);
    }
  }

  auto seg = rt::ShmSegment::create(cfg_.queue.shm_name, rt::segmentSpecFor(cfg_),
                                    rt::CreateOptions{cfg_.queue.mode, cfg_.queue.group});
  if (!seg) return makeError(seg.error());
  seg_.emplace(std::move(seg.value()));

  auto hal = hal::makeHal(cfg_);
  if (!hal) return makeError(hal.error());
  hal_ = std::move(hal.value());
  if (auto r = hal_->configure(); !r) return makeError("HAL '" + hal_->name() + "': " + r.error());

  if (cfg_.policy.source == "trajectory") {
    auto src = policy::TrajectorySource::create(cfg_, *seg_);
    if (!src) return makeError(src.error());
    traj_ = std::move(src.value());
  } else if (cfg_.policy.source == "builtin") {
    auto w = policy::InferenceWorker::create(cfg_, *seg_);
    if (!w) return makeError(w.error());
    worker_ = std::move(w.value());
    const policy::FeatureSourceConfig& f = worker_->config().features;
    if (f.usesBoards()) {
      // The cameras and the backbone run in drift-vision (or an external process); driftd
      // only creates the boards and reads them.
      auto v = policy::BoardFeatures::create(cfg_, f, worker_->vlDim());
      if (!v) return makeError(v.error());
      vision_ = std::move(v.value());
      worker_->attachFeatures(vision_.get());
      log_.info(std::string("vision: ") + std::to_string(vision_->cameras().size()) +
                " camera(s), features from '" + policy::toString(f.kind) + "' (drift-vision" +
                (f.kind == policy::FeatureSourceKind::kShm ? " and an external backbone" : "") +
                "), boards " + f.observation_board + " and " + f.feature_board);
    }
  } else if (!cfg_.cameras.empty()) {
    log_.warning("cameras: ignored: cameras feed policy.features of the builtin source");
  }
  auto bridge = DdsTelemetryBridge::create(cfg_);
  if (!bridge) return makeError(bridge.error());
  dds_telemetry_ = std::move(bridge.value());
  // `external`: another process takes the writer lease (docs/queue.md).
  exec_ = std::make_unique<rt::Executor>(cfg_, *hal_, *seg_);
  exec_->attachLog(&ring_);
  loop_ = std::make_unique<rt::RtLoop>(*exec_, cfg_.rt, cfg_.rates);
  seen_lifecycle_ = rt::Lifecycle::kInactive;
  log_.info("lifecycle: unconfigured -> inactive (config " + cfg_.file + ", shm " +
            cfg_.queue.shm_name + ")");
  return {};
}

Result<void> App::activate() {
  if (auto r = hal_->activate(); !r) return makeError("HAL '" + hal_->name() + "': " + r.error());
  hal_active_ = true;
  if (auto r = exec_->activate(); !r) return makeError(r.error());
  log_.startDrain(ring_);
  auto rep = loop_->start(memory_locked_);
  if (!rep) return makeError(rep.error());
  rt_report_ = rep.value();
  for (const auto& w : rt_report_.warnings)
    log_.warning(w);
  // READY=1 must mean "the executor is ticking on real state": wait for its first tick.
  const int64_t until = rt::monotonicNs() + 5'000'000'000LL;
  while (seg_->telemetry()->ticks.load(std::memory_order_relaxed) == 0) {
    if (rt::monotonicNs() > until || !loop_->running()) {
      return makeError("executor: no tick within 5 s of starting the RT loop");
    }
    ::usleep(1000);
  }
  rt::StateSnapshot first;
  if (!rt::StateBoard(seg_->state()).read(first)) {
    return makeError("executor: the StateBoard holds no state after the first tick");
  }
  if (traj_) {
    if (auto r = traj_->start(); !r) return makeError(r.error());
  }
  if (worker_) {
    if (auto r = worker_->start(); !r) return makeError(r.error());
  }
  seen_lifecycle_ = exec_->lifecycle();
  log_.info(std::string("lifecycle: inactive -> ") + rt::toString(seen_lifecycle_) + " (" +
            std::to_string(cfg_.robot.joints.size()) + " joints, " +
            std::to_string(static_cast<int>(cfg_.rates.motorHz())) + " Hz motor rate, hal " +
            hal_->name() + ", source " + cfg_.policy.source + ", shm " + cfg_.queue.shm_name + ")");
  return {};
}

void App::pollMailbox() {
  rt::SegmentHeader* h = seg_->header();
  // acquire: pairs with the requester's release increment (its mailbox_cmd store is visible).
  const uint64_t seq = h->mailbox_seq.load(std::memory_order_acquire);
  // relaxed: only the supervisor writes mailbox_ack.
  if (seq == h->mailbox_ack.load(std::memory_order_relaxed)) {
    // A requester that died between taking the mailbox (CAS of mailbox_cmd) and bumping
    // mailbox_seq would block every later estop/reset: free the mailbox after 2 s.
    // relaxed: a stale-state check only; the CAS below orders against a live requester.
    uint32_t held = h->mailbox_cmd.load(std::memory_order_relaxed);
    const int64_t now = rt::monotonicNs();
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
      exec_->requestEstop();
      break;
    case rt::MailboxCommand::kReset:
      if (exec_->lifecycle() != rt::Lifecycle::kFault) {
        log_.warning(std::string("reset requested through the mailbox refused: the executor is ") +
                     rt::toString(exec_->lifecycle()) + ", not in fault");
      } else {
        log_.info(std::string("reset requested through the mailbox: clearing fault ") +
                  rt::toString(exec_->fault()));
        exec_->requestReset();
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

void App::pollWatchdog(int64_t now) {
  if (now < next_wd_ns_) return;
  next_wd_ns_ = now + wd_period_ns_;
  const uint64_t ticks = seg_->telemetry()->ticks.load(std::memory_order_relaxed);
  if (ticks != wd_last_ticks_ && loop_->running()) {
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

void App::reload() {
  notify_.reloading("reloading " + cfg_.file);
  auto loaded = validateAll(opts_.config_path, {opts_.shm_name});
  if (!loaded) {
    log_.error("SIGHUP: reload failed, keeping the running configuration: " + loaded.error());
    notify_.ready(summary());
    return;
  }
  const ReloadPlan plan = planReload(cfg_, loaded.value());
  applyLive(plan, loaded.value(), cfg_);
  log_.setLevel(toLogLevel(cfg_.logging.level));
  ++reloads_;
  if (plan.applied.empty() && plan.refused.empty()) {
    log_.info("SIGHUP: " + cfg_.file + " reloaded, nothing changed");
  } else if (!plan.applied.empty()) {
    log_.info("SIGHUP: reloaded " + joinKeys(plan.applied) + " (logging.level " +
              config::toString(cfg_.logging.level) + ", telemetry.status_period_s " +
              std::to_string(cfg_.telemetry.status_period_s) + ")");
  }
  if (!plan.refused.empty()) {
    log_.warning("SIGHUP: refused to reload " + joinKeys(plan.refused) +
                 ": not live in a running executor (restart driftd to apply); the running "
                 "values stay in force");
  }
  notify_.ready(summary());
}

std::string App::summary() const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%s%s%s | %.0f Hz | late p99 %.0f us | adopted %" PRIu64 " | underruns %" PRIu64
                " | overruns %" PRIu64 " | faults %" PRIu64,
                rt::toString(s.lifecycle), s.fault == rt::FaultCode::kNone ? "" : " ",
                s.fault == rt::FaultCode::kNone ? "" : rt::toString(s.fault), s.motor_hz,
                s.lateness.p99_us, s.adopted, s.underruns, s.overruns, s.faults);
  return buf;
}

void App::printStatus(double elapsed_s) {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  const uint64_t dt = s.ticks - last_ticks_;
  last_ticks_ = s.ticks;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "\r[%6.1fs] %-6s %5" PRIu64
                " ticks/s  late p99 %4.0f us max %5.0f us  adopted %" PRIu64 "  underruns %" PRIu64
                "  overruns %" PRIu64 "  faults %" PRIu64 " %s   ",
                elapsed_s, rt::toString(s.lifecycle),
                static_cast<uint64_t>(static_cast<double>(dt) / cfg_.telemetry.status_period_s),
                s.lateness.p99_us, s.lateness.max_us, s.adopted, s.underruns, s.overruns, s.faults,
                s.fault == rt::FaultCode::kNone ? "" : rt::toString(s.fault));
  std::string line = buf;
  if (vision_) {
    const std::string why = vision_->lastRefusal();
    if (!why.empty()) line += " no request: " + why + "   ";
  }
  log_.raw(line);
}

int App::run() {
  const sigset_t set = shutdownSignals(true);
  const int64_t t0 = rt::monotonicNs();
  auto statusPeriodNs = [this] {
    return static_cast<int64_t>(cfg_.telemetry.status_period_s * 1e9);
  };
  int64_t next_status = t0 + statusPeriodNs();
  // Check progress (and ping) at a quarter of systemd's watchdog period; without a watchdog,
  // still detect and log a stalled executor within 250 ms.
  wd_period_ns_ = notify_.watchdogUsec() > 0
                      ? static_cast<int64_t>(notify_.watchdogUsec()) * 1000 / 4
                      : 250'000'000LL;
  wd_last_ticks_ = 0;
  next_wd_ns_ = t0;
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
    seg_->header()->daemon_heartbeat.fetch_add(1, std::memory_order_relaxed);
    const int64_t now = rt::monotonicNs();
    if (vision_) vision_->beat(now);
    const double elapsed = static_cast<double>(now - t0) / 1e9;
    if (opts_.test_hang_after_s > 0.0 && !hang_injected_ && elapsed >= opts_.test_hang_after_s) {
      hang_injected_ = true;
      log_.warning("TEST ONLY (--test-hang-executor-after): freezing the executor loop");
      loop_->setHangForTest(true);
    }
    pollWatchdog(now);
    const rt::Lifecycle lc = exec_->lifecycle();
    if (lc != seen_lifecycle_) {
      // The transition itself was logged from the RT ring; export it to systemd now.
      seen_lifecycle_ = lc;
      notify_.status(summary());
    }
    if (dds_telemetry_) {
      if (auto r = dds_telemetry_->maybePublish(*seg_, now); !r) log_.warning(r.error());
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
    if (!loop_->running()) {
      log_.error("the executor thread stopped unexpectedly");
      break;
    }
  }
  const double elapsed = static_cast<double>(rt::monotonicNs() - t0) / 1e9;
  shutdown();
  int code = safe_stop_reached_ ? 0 : 1;
  if (!opts_.report_json.empty()) {
    if (auto r = writeReport(elapsed); !r) {
      log_.error(r.error());
      code = 1;
    } else {
      log_.info("report written to " + opts_.report_json);
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  log_.info("done: " + std::to_string(s.ticks) + " ticks, " + std::to_string(s.adopted) +
            " chunks adopted, " + std::to_string(s.underruns) + " underruns, " +
            std::to_string(s.overruns) + " overruns, " + std::to_string(s.faults) +
            " faults, lateness p99 " + std::to_string(static_cast<int>(s.lateness.p99_us)) +
            " us, exit " + std::to_string(code));
  return code;
}

void App::shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  if (loop_ && loop_->running()) notify_.stopping("stopping: decelerating to the safe state");
  if (traj_) traj_->stop();
  if (worker_) worker_->stop();
  if (loop_) {
    if (loop_->running()) {
      // The safe stop always runs to its end (or its bound): further SIGTERM/SIGINT are only
      // counted and logged here, never allowed to cut it short. SIGKILL is the only way out.
      exec_->requestSafeStop();
      const sigset_t set = shutdownSignals(false);
      const double bound_s = cfg_.executor.decelerate_time_s + 1.0;
      const int64_t until = rt::monotonicNs() + static_cast<int64_t>(bound_s * 1e9);
      const timespec wait{0, 2'000'000};
      while (!exec_->safeStopped() && loop_->running() && rt::monotonicNs() < until) {
        const int sig = sigtimedwait(&set, nullptr, &wait);
        if (sig == SIGINT || sig == SIGTERM) {
          ++shutdown_signals_;
          log_.warning(std::string(signalName(sig)) +
                       " during shutdown: the safe stop continues (it is bounded by " +
                       std::to_string(bound_s) + " s; SIGKILL skips it)");
        }
      }
      safe_stop_reached_ = loop_->stop(0.0);
      if (safe_stop_reached_) {
        log_.info("safe state reached: the robot holds still");
      } else {
        log_.error("the safe state was not reached within " + std::to_string(bound_s) + " s");
      }
    }
    loop_.reset();
  }
  if (hal_ && hal_active_) {
    if (auto r = hal_->deactivate(); !r) log_.error("HAL deactivate: " + r.error());
    hal_active_ = false;
    log_.info(std::string("lifecycle: ") +
              rt::toString(exec_ ? exec_->lifecycle() : seen_lifecycle_) + " -> inactive (HAL '" +
              hal_->name() + "' deactivated)");
  }
  log_.stopDrain();
}

Result<void> App::writeReport(double elapsed_s) const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  const auto adoptions = rt::readAdoptions(*seg_->telemetry(), 0);
  std::ofstream out(opts_.report_json);
  if (!out) return errnoError("cannot write report '" + opts_.report_json + "'");
  out << "{\"driftd\":{\"config\":\"" << jsonEscape(cfg_.file) << "\",\"hal\":\""
      << jsonEscape(hal_->name()) << "\",\"source\":\"" << cfg_.policy.source
      << "\",\"duration_s\":" << elapsed_s
      << ",\"safe_stop\":" << (safe_stop_reached_ ? "true" : "false")
      << ",\"signals_during_shutdown\":" << shutdown_signals_ << ",\"reloads\":" << reloads_
      << ",\"watchdog_pings\":" << notify_.watchdogPings() << ",\"log_records\":" << log_.drained()
      << ",\"log_records_lost\":" << ring_.lost()
      << ",\"trajectory_chunks_published\":" << (traj_ ? traj_->published() : 0)
      << ",\"worker\":" << (worker_ ? worker_->statsJson() : std::string("null"))
      << ",\"vision\":" << (vision_ ? vision_->statsJson() : std::string("null")) << "},"
      << "\"rt\":{\"sched_fifo\":" << (rt_report_.fifo ? "true" : "false")
      << ",\"memory_locked\":" << (memory_locked_ ? "true" : "false")
      << ",\"preempt_rt\":" << (env_.preempt_rt ? "true" : "false")
      << ",\"priority\":" << cfg_.rt.priority << "},\"telemetry\":" << rt::toJson(s, adoptions)
      << "}\n";
  if (!out) return errnoError("cannot write report '" + opts_.report_json + "'");
  return {};
}

}  // namespace drift::daemon
