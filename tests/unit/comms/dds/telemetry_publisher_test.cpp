// TelemetryPublisher: what a ROS 2 tool subscribing on the same domain receives.

#include "comms/dds/telemetry_publisher.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

#include "ros2_msgs.h"

namespace drift::comms::dds {
namespace {

TelemetryConfig cfg(uint32_t domain) {
  setenv("CYCLONEDDS_URI", "file://" DRIFT_DDS_LOOPBACK_XML, 1);
  TelemetryConfig c;
  c.participant = ParticipantConfig{domain, DRIFT_DDS_LOOPBACK_XML};
  c.joint_names = {"shoulder", "elbow"};
  c.frame_id = "base";
  c.topics.joint_states = config::kDefaultJointStatesTopic;
  c.topics.joint_commands = config::kDefaultJointCommandsTopic;
  return c;
}

template <typename Sample>
bool takeOne(dds_entity_t reader, Sample& out, const dds_topic_descriptor_t* desc, int seconds,
             const std::function<void(const Sample&)>& check) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  do {
    void* buf[1] = {nullptr};
    dds_sample_info_t info;
    if (dds_take(reader, buf, &info, 1, 1) > 0 && info.valid_data) {
      std::memcpy(&out, buf[0], sizeof(Sample));
      check(*static_cast<const Sample*>(buf[0]));
      dds_return_loan(reader, buf, 1);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  } while (std::chrono::steady_clock::now() < end);
  (void)desc;
  return false;
}

TEST(TelemetryPublisher, PublishesJointStatesCommandsAndStatus) {
  const TelemetryConfig c = cfg(80);
  auto pub = TelemetryPublisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error();

  auto sub = Participant::create(c.participant);
  ASSERT_TRUE(sub.ok()) << sub.error();
  auto tj = sub.value()->topic(&sensor_msgs_msg_dds__JointState__desc, c.topics.joint_states);
  auto tc = sub.value()->topic(&sensor_msgs_msg_dds__JointState__desc, c.topics.joint_commands);
  auto ts = sub.value()->topic(&drift_msgs_msg_dds__Status__desc, c.topics.status);
  ASSERT_TRUE(tj.ok() && tc.ok() && ts.ok());
  // Reliable readers, as `ros2 topic echo` uses by default.
  const QosSpec rel = defaultQos(QosProfile::kTelemetry);
  auto rj = sub.value()->reader(tj.value(), rel);
  auto rc = sub.value()->reader(tc.value(), rel);
  auto rs = sub.value()->reader(ts.value(), rel);
  ASSERT_TRUE(rj.ok() && rc.ok() && rs.ok());

  TelemetrySample s;
  s.step = 1234;
  s.chunk_seq = 56;
  s.epoch = 2;
  s.measured_delay_steps = 3.0;
  s.tick_jitter = {1000, 20'000, 80'000, 150'000};
  s.overruns = 1;
  s.hal_stale_events = 4;
  s.fault_state = FaultState::kSafeState;
  std::strcpy(s.fault_reason, "hal_stale");
  s.joints = 2;
  s.position = {0.5, -0.25};
  s.velocity = {0.1, 0.2};
  s.effort = {3.0, 4.0};
  s.command_position = {0.6, -0.3};

  // Publish until the readers have matched and received one of each.
  bool got_j = false, got_c = false, got_s = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!(got_j && got_c && got_s) && std::chrono::steady_clock::now() < end) {
    ASSERT_TRUE(pub.value()->publish(s).ok());
    sensor_msgs_msg_dds__JointState_ js;
    drift_msgs_msg_dds__Status_ st;
    if (!got_j) {
      got_j = takeOne<sensor_msgs_msg_dds__JointState_>(
          rj->get(), js, nullptr, 0, [](const sensor_msgs_msg_dds__JointState_& m) {
            ASSERT_EQ(m.name._length, 2U);
            EXPECT_STREQ(m.name._buffer[0], "shoulder");
            EXPECT_STREQ(m.name._buffer[1], "elbow");
            ASSERT_EQ(m.position._length, 2U);
            EXPECT_DOUBLE_EQ(m.position._buffer[1], -0.25);
            EXPECT_DOUBLE_EQ(m.effort._buffer[0], 3.0);
            EXPECT_STREQ(m.header.frame_id, "base");
            EXPECT_GT(m.header.stamp.sec, 0);
          });
    }
    if (!got_c) {
      got_c = takeOne<sensor_msgs_msg_dds__JointState_>(
          rc->get(), js, nullptr, 0, [](const sensor_msgs_msg_dds__JointState_& m) {
            ASSERT_EQ(m.position._length, 2U);
            EXPECT_DOUBLE_EQ(m.position._buffer[0], 0.6);
          });
    }
    if (!got_s) {
      got_s = takeOne<drift_msgs_msg_dds__Status_>(rs->get(), st, nullptr, 0,
                                                   [](const drift_msgs_msg_dds__Status_& m) {
                                                     EXPECT_EQ(m.step, 1234U);
                                                     EXPECT_EQ(m.chunk_seq, 56U);
                                                     EXPECT_EQ(m.epoch, 2U);
                                                     EXPECT_DOUBLE_EQ(m.measured_delay_steps, 3.0);
                                                     EXPECT_EQ(m.tick_jitter.p99_ns, 80'000);
                                                     EXPECT_EQ(m.hal_stale_events, 4U);
                                                     EXPECT_EQ(m.fault_state, 1);
                                                     EXPECT_STREQ(m.fault_reason, "hal_stale");
                                                     EXPECT_STREQ(m.header.frame_id, "base");
                                                     EXPECT_GT(m.header.stamp.sec, 0);
                                                   });
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(got_j);
  EXPECT_TRUE(got_c);
  EXPECT_TRUE(got_s);
  EXPECT_GT(pub.value()->published(), 0U);
}

TEST(TelemetryPublisher, RejectsWrongJointCount) {
  auto pub = TelemetryPublisher::create(cfg(81));
  ASSERT_TRUE(pub.ok()) << pub.error();
  TelemetrySample s;
  s.joints = 3;
  auto r = pub.value()->publish(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("expected 2"), std::string::npos) << r.error();
}

TEST(TelemetryPublisher, DiagnosticsArriveAndDisabledTopicsAreNotCreated) {
  TelemetryConfig c = cfg(82);
  c.topics.joint_states.clear();
  c.topics.status.clear();
  auto pub = TelemetryPublisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error();
  ASSERT_TRUE(pub.value()->publishesDiagnostics());
  auto sub = Participant::create(c.participant);
  ASSERT_TRUE(sub.ok()) << sub.error();
  const QosSpec rel = defaultQos(QosProfile::kTelemetry);
  auto td = sub.value()->topic(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics");
  auto tj = sub.value()->topic(&sensor_msgs_msg_dds__JointState__desc, "rt/joint_states");
  auto ts = sub.value()->topic(&drift_msgs_msg_dds__Status__desc, "rt/drift/status");
  ASSERT_TRUE(td.ok() && tj.ok() && ts.ok());
  auto rd = sub.value()->reader(td.value(), rel);
  auto rj = sub.value()->reader(tj.value(), rel);
  auto rs = sub.value()->reader(ts.value(), rel);
  ASSERT_TRUE(rd.ok() && rj.ok() && rs.ok());

  std::vector<DiagnosticStatusData> d(2);
  d[0].level = DiagnosticLevel::kError;
  d[0].name = "driftd: executor";
  d[0].message = "fault latched: estop";
  d[0].hardware_id = "arm";
  d[0].values = {{"lifecycle", "fault"}, {"fault", "estop"}};
  d[1].level = DiagnosticLevel::kWarn;
  d[1].name = "driftd: hal";
  bool got = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!got && std::chrono::steady_clock::now() < end) {
    ASSERT_TRUE(pub.value()->publishDiagnostics(d, 1'700'000'000'123'000'000LL).ok());
    void* buf[1] = {nullptr};
    dds_sample_info_t info;
    if (dds_take(rd->get(), buf, &info, 1, 1) > 0) {
      if (info.valid_data) {
        got = true;
        const auto* a = static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(buf[0]);
        EXPECT_EQ(a->header.stamp.sec, 1'700'000'000);
        EXPECT_EQ(a->header.stamp.nanosec, 123'000'000U);
        EXPECT_STREQ(a->header.frame_id, "base");
        EXPECT_EQ(a->status._length, 2U);
        if (a->status._length == 2) {
          const auto& e = a->status._buffer[0];
          EXPECT_EQ(e.level, 2);
          EXPECT_STREQ(e.name, "driftd: executor");
          EXPECT_STREQ(e.message, "fault latched: estop");
          EXPECT_STREQ(e.hardware_id, "arm");
          ASSERT_EQ(e.values._length, 2U);
          EXPECT_STREQ(e.values._buffer[1].key, "fault");
          EXPECT_STREQ(e.values._buffer[1].value, "estop");
          EXPECT_EQ(a->status._buffer[1].level, 1);
          EXPECT_EQ(a->status._buffer[1].values._length, 0U);
        }
      }
      dds_return_loan(rd->get(), buf, 1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(got);
  // Matching inside one process is immediate: the diagnostics writer matched, the disabled
  // topics have no writer at all.
  dds_subscription_matched_status_t m{};
  ASSERT_EQ(dds_get_subscription_matched_status(rj->get(), &m), DDS_RETCODE_OK);
  EXPECT_EQ(m.total_count, 0U) << "joint_states is off";
  ASSERT_EQ(dds_get_subscription_matched_status(rs->get(), &m), DDS_RETCODE_OK);
  EXPECT_EQ(m.total_count, 0U) << "status is off";
  // Publishing a sample writes only the configured topics (joint_commands here).
  TelemetrySample s;
  s.joints = 2;
  EXPECT_TRUE(pub.value()->publish(s).ok());
}

}  // namespace
}  // namespace drift::comms::dds
