#include "comms/dds/telemetry_publisher.hpp"

#include <cstring>
#include <ctime>

#include "base/clock.hpp"
#include "drift_msgs.h"
#include "ros2_msgs.h"

namespace drift::comms::dds {

Result<std::unique_ptr<TelemetryPublisher>> TelemetryPublisher::create(const TelemetryConfig& cfg) {
  if (cfg.joint_names.size() > kTelemetryMaxJoints) {
    return makeError("telemetry: at most " + std::to_string(kTelemetryMaxJoints) + " joints");
  }
  std::unique_ptr<TelemetryPublisher> t(new TelemetryPublisher());
  t->cfg_ = cfg;
  auto p = Participant::create(cfg.participant);
  if (!p) return makeError("telemetry: " + p.error());
  t->participant_ = std::move(p.value());
  const QosSpec qos = defaultQos(QosProfile::kTelemetry);
  auto make = [&](const dds_topic_descriptor_t* type, const std::string& name, Entity& topic,
                  Entity& writer) -> Result<void> {
    auto tp = t->participant_->topic(type, name);
    if (!tp) return makeError("telemetry: " + tp.error());
    topic = std::move(tp.value());
    auto w = t->participant_->writer(topic, qos);
    if (!w) return makeError("telemetry: topic '" + name + "': " + w.error());
    writer = std::move(w.value());
    return {};
  };
  if (auto r = make(&sensor_msgs_msg_dds__JointState__desc, cfg.joint_states_topic, t->joint_topic_,
                    t->joint_writer_);
      !r) {
    return makeError(r.error());
  }
  if (auto r = make(&sensor_msgs_msg_dds__JointState__desc, cfg.commands_topic, t->command_topic_,
                    t->command_writer_);
      !r) {
    return makeError(r.error());
  }
  if (auto r = make(&drift_msg_Status_desc, cfg.status_topic, t->status_topic_, t->status_writer_);
      !r) {
    return makeError(r.error());
  }
  for (auto& n : t->cfg_.joint_names)
    t->name_ptrs_.push_back(n.data());
  return t;
}

TelemetryPublisher::~TelemetryPublisher() {
  joint_writer_.reset();
  command_writer_.reset();
  status_writer_.reset();
}

namespace {

void fillJointState(sensor_msgs_msg_dds__JointState_& js, int64_t stamp_ns, const char* frame,
                    std::vector<char*>& names, uint32_t n, const double* q, const double* dq,
                    const double* tau) {
  std::memset(&js, 0, sizeof(js));
  js.header.stamp.sec = static_cast<int32_t>(stamp_ns / 1'000'000'000LL);
  js.header.stamp.nanosec = static_cast<uint32_t>(stamp_ns % 1'000'000'000LL);
  js.header.frame_id = const_cast<char*>(frame);  // NOLINT: read-only use by dds_write
  js.name._buffer = names.data();
  js.name._length = js.name._maximum = n;
  auto seq = [n](dds_sequence_double& s, const double* v) {
    s._buffer = const_cast<double*>(v);  // NOLINT: read-only use by dds_write
    s._length = s._maximum = n;
    s._release = false;
  };
  seq(js.position, q);
  seq(js.velocity, dq);
  seq(js.effort, tau);
}

void fillSummary(drift_msg_LatencySummary& d, const LatencySummaryData& s) {
  d.count = s.count;
  d.p50_ns = s.p50_ns;
  d.p99_ns = s.p99_ns;
  d.max_ns = s.max_ns;
}

}  // namespace

Result<void> TelemetryPublisher::publish(const TelemetrySample& s) {
  if (s.joints != cfg_.joint_names.size()) {
    return makeError("telemetry: sample has " + std::to_string(s.joints) + " joints, expected " +
                     std::to_string(cfg_.joint_names.size()));
  }
  int64_t stamp = s.stamp_ns;
  if (stamp == 0) stamp = base::realtimeNs();
  sensor_msgs_msg_dds__JointState_ js;
  fillJointState(js, stamp, cfg_.frame_id.c_str(), name_ptrs_, s.joints, s.position.data(),
                 s.velocity.data(), s.effort.data());
  if (const dds_return_t rc = dds_write(joint_writer_.get(), &js); rc != DDS_RETCODE_OK) {
    return ddsError("telemetry: write " + cfg_.joint_states_topic, rc);
  }
  fillJointState(js, stamp, cfg_.frame_id.c_str(), name_ptrs_, s.joints, s.command_position.data(),
                 s.command_velocity.data(), s.command_effort.data());
  if (const dds_return_t rc = dds_write(command_writer_.get(), &js); rc != DDS_RETCODE_OK) {
    return ddsError("telemetry: write " + cfg_.commands_topic, rc);
  }
  drift_msg_Status st;
  std::memset(&st, 0, sizeof(st));
  st.stamp_ns = stamp;
  st.step = s.step;
  st.chunk_seq = s.chunk_seq;
  st.epoch = s.epoch;
  st.measured_delay_steps = s.measured_delay_steps;
  fillSummary(st.tick_jitter, s.tick_jitter);
  fillSummary(st.hal_round_trip, s.hal_round_trip);
  st.overruns = s.overruns;
  st.underruns = s.underruns;
  st.hal_stale_events = s.hal_stale_events;
  st.fault_state = static_cast<uint8_t>(s.fault_state);
  std::memcpy(st.fault_reason, s.fault_reason, sizeof(s.fault_reason));
  st.fault_reason[sizeof(st.fault_reason) - 1] = '\0';
  if (const dds_return_t rc = dds_write(status_writer_.get(), &st); rc != DDS_RETCODE_OK) {
    return ddsError("telemetry: write " + cfg_.status_topic, rc);
  }
  ++published_;
  return {};
}

}  // namespace drift::comms::dds
