#include "comms/dds/telemetry_publisher.hpp"

#include <cstring>
#include <ctime>

#include "base/clock.hpp"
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
    if (name.empty()) return {};  // not published
    auto tp = t->participant_->topic(type, name);
    if (!tp) return makeError("telemetry: " + tp.error());
    topic = std::move(tp.value());
    auto w = t->participant_->writer(topic, qos);
    if (!w) return makeError("telemetry: topic '" + name + "': " + w.error());
    writer = std::move(w.value());
    return {};
  };
  const config::DdsTelemetryTopics& n = cfg.topics;
  for (const auto& r :
       {make(&sensor_msgs_msg_dds__JointState__desc, n.joint_states, t->joint_topic_,
             t->joint_writer_),
        make(&sensor_msgs_msg_dds__JointState__desc, n.joint_commands, t->command_topic_,
             t->command_writer_),
        make(&drift_msgs_msg_dds__Status__desc, n.status, t->status_topic_, t->status_writer_),
        make(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, n.diagnostics, t->diag_topic_,
             t->diag_writer_)}) {
    if (!r) return makeError(r.error());
  }
  for (auto& name : t->cfg_.joint_names)
    t->name_ptrs_.push_back(name.data());
  return t;
}

TelemetryPublisher::~TelemetryPublisher() {
  joint_writer_.reset();
  command_writer_.reset();
  status_writer_.reset();
  diag_writer_.reset();
}

namespace {

void fillStamp(builtin_interfaces_msg_dds__Time_& t, int64_t stamp_ns) {
  t.sec = static_cast<int32_t>(stamp_ns / 1'000'000'000LL);
  t.nanosec = static_cast<uint32_t>(stamp_ns % 1'000'000'000LL);
}

void fillJointState(sensor_msgs_msg_dds__JointState_& js, int64_t stamp_ns, const char* frame,
                    std::vector<char*>& names, uint32_t n, const double* q, const double* dq,
                    const double* tau) {
  std::memset(&js, 0, sizeof(js));
  fillStamp(js.header.stamp, stamp_ns);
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

void fillSummary(drift_msgs_msg_dds__LatencySummary_& d, const LatencySummaryData& s) {
  d.count = s.count;
  d.p50_ns = s.p50_ns;
  d.p99_ns = s.p99_ns;
  d.max_ns = s.max_ns;
}

char* mut(const std::string& s) {
  return const_cast<char*>(s.c_str());  // NOLINT: read-only use by dds_write
}

}  // namespace

Result<void> TelemetryPublisher::publish(const TelemetrySample& s) {
  int64_t stamp = s.stamp_ns;
  if (stamp == 0) stamp = base::realtimeNs();
  if (s.has_joints && (joint_writer_.valid() || command_writer_.valid())) {
    if (s.joints != cfg_.joint_names.size()) {
      return makeError("telemetry: sample has " + std::to_string(s.joints) + " joints, expected " +
                       std::to_string(cfg_.joint_names.size()));
    }
    sensor_msgs_msg_dds__JointState_ js;
    if (joint_writer_.valid()) {
      fillJointState(js, stamp, cfg_.frame_id.c_str(), name_ptrs_, s.joints, s.position.data(),
                     s.velocity.data(), s.effort.data());
      if (const dds_return_t rc = dds_write(joint_writer_.get(), &js); rc != DDS_RETCODE_OK) {
        return ddsError("telemetry: write " + cfg_.topics.joint_states, rc);
      }
    }
    if (command_writer_.valid()) {
      fillJointState(js, stamp, cfg_.frame_id.c_str(), name_ptrs_, s.joints,
                     s.command_position.data(), s.command_velocity.data(), s.command_effort.data());
      if (const dds_return_t rc = dds_write(command_writer_.get(), &js); rc != DDS_RETCODE_OK) {
        return ddsError("telemetry: write " + cfg_.topics.joint_commands, rc);
      }
    }
  }
  if (status_writer_.valid()) {
    drift_msgs_msg_dds__Status_ st;
    std::memset(&st, 0, sizeof(st));
    fillStamp(st.header.stamp, stamp);
    st.header.frame_id = mut(cfg_.frame_id);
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
    static_assert(sizeof(st.fault_reason) == sizeof(s.fault_reason) + 1);
    std::memcpy(st.fault_reason, s.fault_reason, sizeof(s.fault_reason));
    st.fault_reason[sizeof(s.fault_reason) - 1] = '\0';
    if (const dds_return_t rc = dds_write(status_writer_.get(), &st); rc != DDS_RETCODE_OK) {
      return ddsError("telemetry: write " + cfg_.topics.status, rc);
    }
  }
  ++published_;
  return {};
}

Result<void> TelemetryPublisher::publishDiagnostics(
    const std::vector<DiagnosticStatusData>& statuses, int64_t stamp_ns) {
  if (!diag_writer_.valid()) return {};
  if (stamp_ns == 0) stamp_ns = base::realtimeNs();
  // Borrowed views of the caller's strings: dds_write serializes before it returns.
  std::vector<diagnostic_msgs_msg_dds__DiagnosticStatus_> st(statuses.size());
  std::vector<std::vector<diagnostic_msgs_msg_dds__KeyValue_>> kvs(statuses.size());
  for (size_t i = 0; i < statuses.size(); ++i) {
    const DiagnosticStatusData& d = statuses[i];
    auto& kv = kvs[i];
    kv.resize(d.values.size());
    for (size_t k = 0; k < d.values.size(); ++k) {
      kv[k].key = mut(d.values[k].key);
      kv[k].value = mut(d.values[k].value);
    }
    auto& s = st[i];
    std::memset(&s, 0, sizeof(s));
    s.level = static_cast<uint8_t>(d.level);
    s.name = mut(d.name);
    s.message = mut(d.message);
    s.hardware_id = mut(d.hardware_id);
    s.values._buffer = kv.data();
    s.values._length = s.values._maximum = static_cast<uint32_t>(kv.size());
    s.values._release = false;
  }
  diagnostic_msgs_msg_dds__DiagnosticArray_ a;
  std::memset(&a, 0, sizeof(a));
  fillStamp(a.header.stamp, stamp_ns);
  a.header.frame_id = mut(cfg_.frame_id);
  a.status._buffer = st.data();
  a.status._length = a.status._maximum = static_cast<uint32_t>(st.size());
  a.status._release = false;
  if (const dds_return_t rc = dds_write(diag_writer_.get(), &a); rc != DDS_RETCODE_OK) {
    return ddsError("telemetry: write " + cfg_.topics.diagnostics, rc);
  }
  return {};
}

}  // namespace drift::comms::dds
