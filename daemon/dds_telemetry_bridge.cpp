#include "daemon/dds_telemetry_bridge.hpp"

#include <cstring>

#include "hal/dds/dds_telemetry.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

Result<std::unique_ptr<DdsTelemetryBridge>> DdsTelemetryBridge::create(const config::Config& cfg) {
  if (cfg.hal.type != "dds") return std::unique_ptr<DdsTelemetryBridge>();
  auto tc = hal::ddsTelemetryConfig(cfg);
  if (!tc) return makeError("DDS telemetry: " + tc.error());
  auto pub = comms::dds::TelemetryPublisher::create(tc.value());
  if (!pub) return makeError("DDS telemetry: " + pub.error());
  return std::unique_ptr<DdsTelemetryBridge>(new DdsTelemetryBridge(
      std::move(pub.value()), static_cast<uint32_t>(cfg.robot.joints.size())));
}

Result<void> DdsTelemetryBridge::maybePublish(const rt::ShmSegment& seg, int64_t now_ns) {
  if (now_ns < next_ns_) return {};
  next_ns_ = now_ns + kPeriodNs;
  rt::StateSnapshot st;
  if (!rt::StateBoard(seg.state()).read(st)) return {};  // executor not ticking yet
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
  s.fault_state = t.lifecycle == rt::Lifecycle::kFault ? comms::dds::FaultState::kLatchedFault
                                                       : comms::dds::FaultState::kRunning;
  std::strncpy(s.fault_reason, rt::toString(t.fault), sizeof(s.fault_reason) - 1);
  s.joints = joints_;
  for (uint32_t j = 0; j < joints_ && j < comms::dds::kTelemetryMaxJoints; ++j) {
    s.position[j] = st.state.position[j];
    s.velocity[j] = st.state.velocity[j];
    s.effort[j] = st.state.effort[j];
    s.command_position[j] = st.command[j];
  }
  return pub_->publish(s);
}

}  // namespace drift::daemon
