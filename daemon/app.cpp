#include "daemon/app.hpp"

#include <signal.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>

#include "hal/hal_factory.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

namespace {

void logLine(const std::string& s) {
  std::fprintf(stderr, "driftd: %s\n", s.c_str());
}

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

}  // namespace

App::~App() {
  shutdown();
}

Result<void> App::configure() {
  auto cfg = config::loadConfig(opts_.config_path);
  if (!cfg) return makeError(cfg.error());
  cfg_ = std::move(cfg.value());
  if (!opts_.shm_name.empty()) cfg_.queue.shm_name = opts_.shm_name;

  env_ = rt::probeRtEnvironment();
  logLine(env_.describe());
  if (cfg_.rt.enforce && !env_.preempt_rt) {
    logLine("warning: rt.enforce is set but the kernel is not PREEMPT_RT; latency is best effort");
  }
  if (cfg_.rt.lock_memory) {
    auto r = rt::lockMemory();
    memory_locked_ = r.ok();
    if (!r) {
      if (cfg_.rt.enforce) return makeError(r.error());
      logLine("warning: " + r.error());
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
      logLine("warning: " + e.message);
    }
  }

  rt::SegmentSpec spec;
  spec.horizon = cfg_.queue.horizon;
  spec.dims = cfg_.queue.dims;
  spec.capacity = cfg_.queue.capacity;
  spec.joints = static_cast<uint32_t>(cfg_.robot.joints.size());
  spec.action_hz = cfg_.rates.action_hz;
  spec.ticks_per_step = cfg_.rates.ticks_per_step;
  auto seg = rt::ShmSegment::create(cfg_.queue.shm_name, spec,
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
  }
  // `external`: another process takes the writer lease (docs/queue.md).
  exec_ = std::make_unique<rt::Executor>(cfg_, *hal_, *seg_);
  loop_ = std::make_unique<rt::RtLoop>(*exec_, cfg_.rt, cfg_.rates);
  return {};
}

Result<void> App::activate() {
  if (auto r = hal_->activate(); !r) return makeError("HAL '" + hal_->name() + "': " + r.error());
  hal_active_ = true;
  if (auto r = exec_->activate(); !r) return makeError(r.error());
  auto rep = loop_->start(memory_locked_);
  if (!rep) return makeError(rep.error());
  rt_report_ = rep.value();
  for (const auto& w : rt_report_.warnings)
    logLine("warning: " + w);
  if (traj_) {
    if (auto r = traj_->start(); !r) return makeError(r.error());
  }
  if (worker_) {
    if (auto r = worker_->start(); !r) return makeError(r.error());
  }
  logLine("active: " + std::to_string(cfg_.robot.joints.size()) + " joints, " +
          std::to_string(static_cast<int>(cfg_.rates.motorHz())) + " Hz motor rate, hal " +
          hal_->name() + ", source " + cfg_.policy.source + ", shm " + cfg_.queue.shm_name);
  return {};
}

void App::pollMailbox() {
  rt::SegmentHeader* h = seg_->header();
  const uint64_t seq = h->mailbox_seq.load(std::memory_order_acquire);
  if (seq == h->mailbox_ack.load(std::memory_order_relaxed)) return;
  const auto cmd = static_cast<rt::MailboxCommand>(h->mailbox_cmd.load(std::memory_order_relaxed));
  switch (cmd) {
    case rt::MailboxCommand::kEstop:
      logLine("e-stop requested through the mailbox");
      exec_->requestEstop();
      break;
    case rt::MailboxCommand::kReset:
      logLine("reset requested through the mailbox");
      exec_->requestReset();
      break;
    default:
      logLine("ignoring unknown mailbox command " + std::to_string(static_cast<uint32_t>(cmd)));
      break;
  }
  h->mailbox_ack.store(seq, std::memory_order_release);
}

void App::printStatus(double elapsed_s) {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  const uint64_t dt = s.ticks - last_ticks_;
  last_ticks_ = s.ticks;
  std::fprintf(stderr,
               "\r[%6.1fs] %-6s %5" PRIu64
               " ticks/s  late p99 %4.0f us max %5.0f us  adopted %" PRIu64 "  underruns %" PRIu64
               "  overruns %" PRIu64 "  faults %" PRIu64 " %s   ",
               elapsed_s, rt::toString(s.lifecycle),
               static_cast<uint64_t>(static_cast<double>(dt) / cfg_.telemetry.status_period_s),
               s.lateness.p99_us, s.lateness.max_us, s.adopted, s.underruns, s.overruns, s.faults,
               s.fault == rt::FaultCode::kNone ? "" : rt::toString(s.fault));
  std::fflush(stderr);
}

int App::run() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  const int64_t t0 = rt::monotonicNs();
  int64_t next_status = t0 + static_cast<int64_t>(cfg_.telemetry.status_period_s * 1e9);
  const timespec wait{0, 20'000'000};
  while (true) {
    const int sig = sigtimedwait(&set, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM) {
      if (opts_.status_line) std::fprintf(stderr, "\n");
      logLine(std::string("received ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
              ": stopping safely");
      break;
    }
    if (sig == SIGHUP) logLine("SIGHUP: configuration reload is not supported; ignoring");
    pollMailbox();
    seg_->header()->daemon_heartbeat.fetch_add(1, std::memory_order_relaxed);
    const int64_t now = rt::monotonicNs();
    const double elapsed = static_cast<double>(now - t0) / 1e9;
    if (now >= next_status) {
      if (opts_.status_line) printStatus(elapsed);
      next_status += static_cast<int64_t>(cfg_.telemetry.status_period_s * 1e9);
    }
    if (opts_.duration_s > 0.0 && elapsed >= opts_.duration_s) {
      if (opts_.status_line) std::fprintf(stderr, "\n");
      logLine("duration reached: stopping safely");
      break;
    }
    if (!loop_->running()) {
      logLine("error: the executor thread stopped unexpectedly");
      break;
    }
  }
  const double elapsed = static_cast<double>(rt::monotonicNs() - t0) / 1e9;
  shutdown();
  int code = safe_stop_reached_ ? 0 : 1;
  if (!opts_.report_json.empty()) {
    if (auto r = writeReport(elapsed); !r) {
      logLine("error: " + r.error());
      code = 1;
    } else {
      logLine("report written to " + opts_.report_json);
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg_);
  logLine("done: " + std::to_string(s.ticks) + " ticks, " + std::to_string(s.adopted) +
          " chunks adopted, " + std::to_string(s.underruns) + " underruns, " +
          std::to_string(s.overruns) + " overruns, " + std::to_string(s.faults) +
          " faults, lateness p99 " + std::to_string(static_cast<int>(s.lateness.p99_us)) + " us");
  return code;
}

void App::shutdown() {
  if (traj_) traj_->stop();
  if (worker_) worker_->stop();
  if (loop_) {
    if (loop_->running()) {
      const double timeout = cfg_.executor.decelerate_time_s + 1.0;
      safe_stop_reached_ = loop_->stop(timeout);
      if (!safe_stop_reached_) logLine("error: the safe state was not reached within the timeout");
    }
    loop_.reset();
  }
  if (hal_ && hal_active_) {
    if (auto r = hal_->deactivate(); !r) logLine("error: HAL deactivate: " + r.error());
    hal_active_ = false;
  }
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
      << ",\"trajectory_chunks_published\":" << (traj_ ? traj_->published() : 0)
      << ",\"worker\":" << (worker_ ? worker_->statsJson() : std::string("null")) << "},"
      << "\"rt\":{\"sched_fifo\":" << (rt_report_.fifo ? "true" : "false")
      << ",\"memory_locked\":" << (memory_locked_ ? "true" : "false")
      << ",\"preempt_rt\":" << (env_.preempt_rt ? "true" : "false")
      << ",\"priority\":" << cfg_.rt.priority << "},\"telemetry\":" << rt::toJson(s, adoptions)
      << "}\n";
  if (!out) return errnoError("cannot write report '" + opts_.report_json + "'");
  return {};
}

}  // namespace drift::daemon
