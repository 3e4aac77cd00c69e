#include "daemon/dds_telemetry_bridge.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "base/clock.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

int64_t nextDeadline(int64_t next_ns, int64_t period_ns, int64_t now_ns, uint64_t* missed) {
  if (next_ns > now_ns) return next_ns;
  const int64_t behind = (now_ns - next_ns) / period_ns + 1;  // grid points at or before now
  *missed += static_cast<uint64_t>(behind);
  return next_ns + behind * period_ns;
}

Result<std::unique_ptr<DdsTelemetryBridge>> DdsTelemetryBridge::create(const config::Config& cfg,
                                                                       const std::string& hal_name,
                                                                       LogSink& log) {
  if (!cfg.telemetry.dds) return std::unique_ptr<DdsTelemetryBridge>();
  const config::DdsTelemetryConfig& d = *cfg.telemetry.dds;
  comms::dds::TelemetryConfig tc;
  tc.participant = d.participant;
  for (const auto& j : cfg.robot.joints)
    tc.joint_names.push_back(j.name);
  tc.topics = d.topics;
  tc.frame_id = d.frame_id;
  auto pub = comms::dds::TelemetryPublisher::create(tc);
  if (!pub) {
    // The publisher's messages start "telemetry: "; name the config section instead.
    std::string m = pub.error();
    if (m.rfind("telemetry: ", 0) == 0) m.erase(0, 11);
    return makeError("telemetry.dds (domain " + std::to_string(d.participant.domain_id) +
                     "): " + m);
  }
  return std::unique_ptr<DdsTelemetryBridge>(
      new DdsTelemetryBridge(std::move(pub.value()), cfg, hal_name, log));
}

DdsTelemetryBridge::DdsTelemetryBridge(std::unique_ptr<comms::dds::TelemetryPublisher> p,
                                       const config::Config& cfg, const std::string& hal_name,
                                       LogSink& log)
    : pub_(std::move(p)),
      diag_(cfg.telemetry.dds->hardware_id, hal_name),
      log_(log),
      joints_(static_cast<uint32_t>(cfg.robot.joints.size())),
      period_ns_(cfg.telemetry.dds->periodNs()),
      wants_joints_(!cfg.telemetry.dds->topics.joint_states.empty() ||
                    !cfg.telemetry.dds->topics.joint_commands.empty()) {}

DdsTelemetryBridge::~DdsTelemetryBridge() {
  stop();
}

void DdsTelemetryBridge::start(const rt::ShmSegment& seg) {
  stop();
  seg_ = &seg;
  {
    std::lock_guard<std::mutex> g(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this] { run(); });
}

void DdsTelemetryBridge::stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> g(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  const TelemetryThreadStats st = stats();
  log_.info("telemetry.dds: " + std::to_string(st.published) + " period(s) published, " +
            std::to_string(st.missed) + " skipped (late), " + std::to_string(st.errors) +
            " failed");
}

TelemetryThreadStats DdsTelemetryBridge::stats() const {
  std::lock_guard<std::mutex> g(mu_);
  return stats_;
}

void DdsTelemetryBridge::run() {
  // steady_clock is CLOCK_MONOTONIC on Linux: wait_until is an absolute deadline on it
  // (pthread_cond_clockwait), and stop() wakes it at once.
  int64_t next = base::monotonicNs() + period_ns_;
  std::unique_lock<std::mutex> lk(mu_);
  while (true) {
    const auto deadline = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next));
    cv_.wait_until(lk, deadline, [this] { return stop_; });
    const bool last = stop_;
    lk.unlock();
    const Result<void> r = publishOnce(*seg_);
    lk.lock();
    if (r) {
      ++stats_.published;
    } else if (stats_.errors++ == 0) {
      log_.warning(r.error() + " (further telemetry errors are counted, not logged)");
    }
    if (last) break;
    next = nextDeadline(next + period_ns_, period_ns_, base::monotonicNs(), &stats_.missed);
  }
}

Result<void> DdsTelemetryBridge::publishOnce(const rt::ShmSegment& seg) {
  const rt::TelemetrySnapshot t = rt::snapshotTelemetry(seg);
  comms::dds::TelemetrySample s;
  s.step = static_cast<uint64_t>(std::max<int64_t>(0, t.current_step));
  s.chunk_seq = t.current_seq;
  s.epoch = static_cast<uint32_t>(t.current_epoch);
  s.measured_delay_steps = static_cast<double>(t.last_delay);
  s.tick_jitter.count = t.lateness.samples;
  s.tick_jitter.p50_ns = static_cast<int64_t>(t.lateness.p50_us * 1000.0);
  s.tick_jitter.p99_ns = static_cast<int64_t>(t.lateness.p99_us * 1000.0);
  s.tick_jitter.max_ns = static_cast<int64_t>(t.lateness.max_us * 1000.0);
  s.overruns = t.overruns;
  s.underruns = t.underruns;
  // The DDS HAL's stale episodes from the shm counter table (0 for HALs without the counter).
  s.hal_stale_events = t.hal.get("dds.stale_events");
  s.fault_state = t.lifecycle == rt::Lifecycle::kFault    ? comms::dds::FaultState::kLatchedFault
                  : t.lifecycle == rt::Lifecycle::kActive ? comms::dds::FaultState::kRunning
                                                          : comms::dds::FaultState::kSafeState;
  std::strncpy(s.fault_reason, rt::toString(t.fault), sizeof(s.fault_reason) - 1);
  s.has_joints = false;
  rt::StateSnapshot st;
  if (wants_joints_ && rt::StateBoard(seg.state()).read(st)) {
    s.has_joints = true;
    s.joints = joints_;
    for (uint32_t j = 0; j < joints_ && j < comms::dds::kTelemetryMaxJoints; ++j) {
      s.position[j] = st.state.position[j];
      s.velocity[j] = st.state.velocity[j];
      s.effort[j] = st.state.effort[j];
      s.command_position[j] = st.command[j];
    }
  }
  s.stamp_ns = base::realtimeNs();
  if (auto r = pub_->publish(s); !r) return r;
  return pub_->publishDiagnostics(diag_.build(t, base::monotonicNs()), s.stamp_ns);
}

}  // namespace drift::daemon
