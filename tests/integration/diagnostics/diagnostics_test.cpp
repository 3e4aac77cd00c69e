// What ROS 2 tools see of a real driftd (sim HAL) with telemetry.dds: a subscriber in this
// process, built from its own IDL written from the standard .msg definitions
// (ros2_reader_msgs.idl, not driftd's), reads rt/diagnostics, rt/drift/status and the renamed
// joint states over Cyclone DDS on loopback. An operator e-stop from driftctl (the shm mailbox,
// another process) turns the executor's entry to ERROR with the fault as its key/value; the
// topics left off are never written.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "tests/integration/diagnostics/ros2_reader.hpp"

namespace drift::ops_test {
namespace {

constexpr uint32_t kDomain = 163;  // this test's own domain (parallel tests use others)

std::string fixed3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

TEST(Diagnostics, RosToolsSeeDriftdAndAnEstopMakesTheExecutorError) {
  Subscriber sub(kDomain);
  ASSERT_TRUE(sub.ok());
  const dds_entity_t diag =
      sub.reader(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics");
  const dds_entity_t status = sub.reader(&drift_msgs_msg_dds__Status__desc, "rt/drift/status");
  const dds_entity_t joints =
      sub.reader(&sensor_msgs_msg_dds__JointState__desc, "rt/test_arm/joint_states");
  // Off unless named: the default joint topics must get no writer.
  const dds_entity_t default_joints =
      sub.reader(&sensor_msgs_msg_dds__JointState__desc, "rt/joint_states");
  const dds_entity_t commands =
      sub.reader(&sensor_msgs_msg_dds__JointState__desc, "rt/drift/joint_commands");
  ASSERT_GT(diag, 0);
  ASSERT_GT(status, 0);
  ASSERT_GT(joints, 0);
  ASSERT_GT(default_joints, 0);
  ASSERT_GT(commands, 0);

  const std::string tel = std::string("telemetry:\n  status_period_s: 1.0\n  dds:\n") +
                          "    domain_id: " + std::to_string(kDomain) +
                          "\n    cyclonedds_config: " DRIFT_DDS_LOOPBACK_XML "\n" +
                          "    rate_hz: 50\n    hardware_id: test-arm\n" +
                          "    topics: {joint_states: rt/test_arm/joint_states}\n";
  Daemon d("diag", {{"telemetry:\n  status_period_s: 1.0\n", tel}});
  ASSERT_TRUE(d.waitMoving()) << d.log();
  auto cfg = config::loadConfig(d.config());
  ASSERT_TRUE(cfg.ok()) << cfg.error();

  // Running: OK, with the counters as key/values.
  Array ok;
  uint64_t before_estop = 0;
  ASSERT_TRUE(takeArray(
      diag,
      [](const Array& a) {
        const Entry* e = a.find("driftd: executor");
        return e != nullptr && e->level == 0 && e->kv.count("chunks_adopted") != 0 &&
               e->kv.at("chunks_adopted") != "0";
      },
      &ok, &before_estop))
      << d.log();
  EXPECT_EQ(ok.frame_id, cfg->robot.name);
  EXPECT_GT(ok.sec, 1'600'000'000) << "header.stamp is wall clock";
  ASSERT_EQ(ok.status.size(), 3U);
  EXPECT_EQ(ok.status[0].name, "driftd: executor");
  EXPECT_EQ(ok.status[1].name, "driftd: hal");
  EXPECT_EQ(ok.status[2].name, "driftd: chunk writer");
  for (const Entry& e : ok.status)
    EXPECT_EQ(e.hardware_id, "test-arm") << e.name;
  const Entry& ex = ok.status[0];
  EXPECT_EQ(ex.message, "active");
  EXPECT_EQ(ex.kv.at("lifecycle"), "active");
  EXPECT_EQ(ex.kv.at("fault"), "none");
  EXPECT_EQ(ex.kv.at("faults"), "0");
  EXPECT_EQ(ex.kv.at("motor_hz"), fixed3(cfg->rates.motorHz()));
  for (const char* k : {"ticks",
                        "step",
                        "chunk_seq",
                        "epoch",
                        "measured_delay_steps",
                        "lateness_samples",
                        "lateness_p50_us",
                        "lateness_p99_us",
                        "lateness_p999_us",
                        "lateness_max_us",
                        "overruns",
                        "max_consecutive_overruns",
                        "underruns",
                        "underrun_ticks",
                        "late_accepted",
                        "late_rejected",
                        "rejected.non_finite",
                        "safety_clamps",
                        "nonfinite_blocked",
                        "max_tracking_error_rad"}) {
    ASSERT_EQ(ex.kv.count(k), 1U) << k;
    EXPECT_FALSE(ex.kv.at(k).empty()) << k;
  }
  EXPECT_GT(std::stoull(ex.kv.at("ticks")), 0U);
  EXPECT_GE(std::stod(ex.kv.at("lateness_p99_us")), std::stod(ex.kv.at("lateness_p50_us")));
  const Entry& hal = ok.status[1];
  EXPECT_EQ(hal.level, 0);
  EXPECT_EQ(hal.kv.at("hal"), "sim");
  EXPECT_EQ(hal.kv.at("read_errors"), "0");
  EXPECT_EQ(hal.kv.at("write_errors"), "0");
  EXPECT_EQ(ok.status[2].kv.count("lease_count"), 1U);

  // rt/drift/status decodes with drift_msgs/Status as a ROS user builds it.
  StatusCopy st;
  ASSERT_TRUE(takeStatus(
      status, [](const StatusCopy& s) { return s.step > 0; }, &st));
  EXPECT_EQ(st.frame_id, cfg->robot.name);
  EXPECT_EQ(st.fault_state, 0);
  EXPECT_EQ(st.fault_reason, "none");

  // The joint states on the renamed topic, joints by name in the robot's order.
  struct Js {
    std::vector<std::string> names;
    std::vector<double> q;
  };
  Js js;
  ASSERT_TRUE((takeUntil<sensor_msgs_msg_dds__JointState_, Js>(
      joints, [](const Js&) { return true; },
      [](const sensor_msgs_msg_dds__JointState_& m) {
        Js c;
        for (uint32_t i = 0; i < m.name._length; ++i)
          c.names.emplace_back(m.name._buffer[i]);
        for (uint32_t i = 0; i < m.position._length; ++i)
          c.q.push_back(m.position._buffer[i]);
        return c;
      },
      &js)));
  ASSERT_EQ(js.names.size(), cfg->robot.joints.size());
  ASSERT_EQ(js.q.size(), cfg->robot.joints.size());
  for (size_t j = 0; j < js.names.size(); ++j) {
    EXPECT_EQ(js.names[j], cfg->robot.joints[j].name);
    EXPECT_TRUE(std::isfinite(js.q[j]));
    EXPECT_GE(js.q[j], cfg->robot.joints[j].position_min);
    EXPECT_LE(js.q[j], cfg->robot.joints[j].position_max);
  }
  // driftd's participant and its writers are discovered (data arrived on three of them); the
  // topics left off have none.
  EXPECT_EQ(matchedWriters(default_joints), 0U);
  EXPECT_EQ(matchedWriters(commands), 0U);
  EXPECT_EQ(matchedWriters(diag), 1U);

  // An operator e-stop through the shm mailbox: the executor's entry goes ERROR.
  const RunResult e = d.ctl({"estop"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  Array err;
  ASSERT_TRUE(takeArray(
      diag,
      [](const Array& a) {
        const Entry* x = a.find("driftd: executor");
        return x != nullptr && x->kv.count("fault") != 0 && x->kv.at("fault") == "estop";
      },
      &err))
      << d.log();
  const Entry* x = err.find("driftd: executor");
  ASSERT_NE(x, nullptr);
  EXPECT_EQ(x->level, 2);
  EXPECT_EQ(x->message, "fault latched: estop");
  EXPECT_EQ(x->kv.at("lifecycle"), "fault");
  EXPECT_EQ(x->kv.at("faults"), "1");
  // An e-stop is no HAL fault: the HAL's entry stays OK.
  ASSERT_NE(err.find("driftd: hal"), nullptr);
  EXPECT_EQ(err.find("driftd: hal")->level, 0);
  // The same keys in every sample (dashboard rows do not come and go).
  EXPECT_EQ(x->keys, ok.status[0].keys);
  ASSERT_TRUE(takeStatus(
      status, [](const StatusCopy& s) { return s.fault_reason == "estop"; }, &st));
  EXPECT_EQ(st.fault_state, 2);

  const auto code = d.stop(SIGTERM);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 3) << d.log();
  EXPECT_TRUE(d.log().find("telemetry.dds: domain 163") != std::string::npos) << d.log();
}

}  // namespace
}  // namespace drift::ops_test
