// TelemetryPublisher: what a ROS 2 tool subscribing on the same domain receives.

#include "comms/dds/telemetry_publisher.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "drift_msgs.h"
#include "ros2_msgs.h"

namespace drift::comms::dds {
namespace {

TelemetryConfig cfg(uint32_t domain) {
  setenv("CYCLONEDDS_URI", "file://" DRIFT_DDS_LOOPBACK_XML, 1);
  TelemetryConfig c;
  c.participant = ParticipantConfig{domain, DRIFT_DDS_LOOPBACK_XML};
  c.joint_names = {"shoulder", "elbow"};
  c.frame_id = "base";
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
  auto tj = sub.value()->topic(&sensor_msgs_msg_dds__JointState__desc, c.joint_states_topic);
  auto tc = sub.value()->topic(&sensor_msgs_msg_dds__JointState__desc, c.commands_topic);
  auto ts = sub.value()->topic(&drift_msg_Status_desc, c.status_topic);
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
    drift_msg_Status st;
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
      got_s = takeOne<drift_msg_Status>(rs->get(), st, nullptr, 0, [](const drift_msg_Status& m) {
        EXPECT_EQ(m.step, 1234U);
        EXPECT_EQ(m.chunk_seq, 56U);
        EXPECT_EQ(m.epoch, 2U);
        EXPECT_DOUBLE_EQ(m.measured_delay_steps, 3.0);
        EXPECT_EQ(m.tick_jitter.p99_ns, 80'000);
        EXPECT_EQ(m.hal_stale_events, 4U);
        EXPECT_EQ(m.fault_state, 1);
        EXPECT_STREQ(m.fault_reason, "hal_stale");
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

}  // namespace
}  // namespace drift::comms::dds
