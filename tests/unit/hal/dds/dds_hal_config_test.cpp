// hal.dds parsing: defaults per profile, strictness (unknown keys, ranges) with the key path
// and file position in the message.

#include "hal/dds/dds_hal_config.hpp"

#include <gtest/gtest.h>

#include "tests/unit/hal/dds/dds_test_support.hpp"

namespace drift::hal {
namespace {

using comms::dds::Reliability;
using test::Spec;

Result<DdsHalConfig> parseWith(const char* profile, const std::string& extra) {
  Spec s;
  s.profile = profile;
  s.extra = extra;
  auto cfg = config::parseConfig(test::makeYaml(s), "/tmp/dds-test.yaml");
  if (!cfg) return makeError(cfg.error());
  return test::ddsSection(cfg.value());
}

TEST(DdsHalConfig, DefaultsPerProfile) {
  auto hg = parseWith("unitree_hg", "");
  ASSERT_TRUE(hg.ok()) << hg.error();
  EXPECT_EQ(hg->command_topic, "rt/lowcmd");
  EXPECT_EQ(hg->state_topic, "rt/lowstate");
  EXPECT_EQ(hg->command_qos.reliability, Reliability::kBestEffort);
  EXPECT_EQ(hg->command_qos.depth, 1U);
  EXPECT_EQ(hg->motor_index, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_DOUBLE_EQ(hg->state_timeout_s, 0.25);
  EXPECT_EQ(hg->participant.config_file, test::loopbackXml());

  auto ros = parseWith("ros2_control", "");
  ASSERT_TRUE(ros.ok()) << ros.error();
  EXPECT_EQ(ros->command_topic, "rt/forward_position_controller/commands");
  EXPECT_EQ(ros->command_qos.reliability, Reliability::kReliable)
      << "a best-effort writer would not match ros2_control's reliable subscription";
  EXPECT_EQ(ros->state_qos.reliability, Reliability::kBestEffort);

  auto native =
      parseWith("drift_native", "    qos:\n      command: {reliability: reliable, depth: 2}\n");
  ASSERT_TRUE(native.ok()) << native.error();
  EXPECT_EQ(native->command_topic, "rt/drift/command");
  EXPECT_EQ(native->command_qos.reliability, Reliability::kReliable);
  EXPECT_EQ(native->command_qos.depth, 2U);
}

TEST(DdsHalConfig, FeedbackInterfacesAndThreads) {
  auto d = parseWith("ros2_control", "");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_DOUBLE_EQ(d->feedback.position_margin, 0.2);
  EXPECT_DOUBLE_EQ(d->feedback.velocity_factor, 3.0);
  EXPECT_DOUBLE_EQ(d->feedback.command_bound, 0.1);
  EXPECT_DOUBLE_EQ(d->feedback.recovery_s, 0.2);
  EXPECT_EQ(d->interfaces, (config::DdsStateInterfaces{true, true, false}));
  EXPECT_EQ(d->threads.priority, 79) << "SCHED_FIFO one below the executor's default 80";
  EXPECT_TRUE(d->threads.cpus.empty());
  EXPECT_FALSE(d->write_from_rt) << "dds_write stays off the RT thread unless asked for";
  auto w = parseWith("unitree_hg", "    write_from_rt: true\n");
  ASSERT_TRUE(w.ok()) << w.error();
  EXPECT_TRUE(w->write_from_rt);
  EXPECT_FALSE(parseWith("unitree_hg", "    write_from_rt: 3\n").ok());
  auto e =
      parseWith("ros2_control",
                "    state_interfaces: [position]\n"
                "    feedback: {position_margin: 0.05, velocity_factor: 2, command_bound: 0.02}\n"
                "    threads: {priority: 0, cpus: [0]}\n");
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_EQ(e->interfaces, (config::DdsStateInterfaces{true, false, false}));
  EXPECT_DOUBLE_EQ(e->feedback.command_bound, 0.02);
  EXPECT_EQ(e->threads.priority, 0);
  EXPECT_EQ(e->threads.cpus, std::vector<int>{0});
  auto no_pos = parseWith("ros2_control", "    state_interfaces: [velocity]\n");
  ASSERT_FALSE(no_pos.ok());
  EXPECT_NE(no_pos.error().find("state_interfaces"), std::string::npos) << no_pos.error();
  auto bad_if = parseWith("ros2_control", "    state_interfaces: [position, torque]\n");
  ASSERT_FALSE(bad_if.ok());
  EXPECT_NE(bad_if.error().find("torque"), std::string::npos) << bad_if.error();
  EXPECT_FALSE(parseWith("ros2_control", "    threads: {priority: 100}\n").ok());
  EXPECT_FALSE(parseWith("ros2_control", "    feedback: {command_bound: 0}\n").ok());
  auto rec = parseWith("ros2_control", "    feedback: {recovery_ms: 500}\n");
  ASSERT_TRUE(rec.ok()) << rec.error();
  EXPECT_DOUBLE_EQ(rec->feedback.recovery_s, 0.5);
  auto short_rec = parseWith("ros2_control", "    feedback: {recovery_ms: 5}\n");
  ASSERT_FALSE(short_rec.ok());
  EXPECT_NE(short_rec.error().find("recovery_ms"), std::string::npos) << short_rec.error();
}

using Threads = std::vector<config::DdsCycloneThread>;

// Cyclone's own threads: just below the HAL's threads, gc at the lowest RT priority.
TEST(DdsHalConfig, CycloneThreadsDefaultBelowTheHalThreads) {
  auto d = parseWith("unitree_hg", "");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->threads.cyclone, (Threads{{"recv", 78},
                                         {"tev", 78},
                                         {"dq.builtins", 78},
                                         {"dq.user", 78},
                                         {"xmit.user", 78},
                                         {"lease", 78},
                                         {"gc", 1}}));
  auto p = parseWith("unitree_hg", "    threads: {priority: 40}\n");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->threads.cyclone.front(), (config::DdsCycloneThread{"recv", 39}));
  EXPECT_EQ(p->threads.cyclone.back(), (config::DdsCycloneThread{"gc", 1}));
  // The HAL's threads at normal scheduling: Cyclone's stay normal too unless asked for.
  auto off = parseWith("unitree_hg", "    threads: {priority: 0}\n");
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_TRUE(off->threads.cyclone.empty());
  auto one = parseWith("unitree_hg", "    threads: {priority: 1}\n");
  ASSERT_TRUE(one.ok()) << one.error();
  EXPECT_TRUE(one->threads.cyclone.empty()) << "nothing lies below FIFO 1";
}

TEST(DdsHalConfig, CycloneThreadsOverrides) {
  auto d = parseWith("ros2_control",
                     "    threads:\n      priority: 60\n      cyclone_priority: 50\n"
                     "      cyclone: {tev: 55, dq.user: 0, gc: 0, fsm: 3}\n");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->threads.cyclone, (Threads{{"recv", 50},
                                         {"tev", 55},
                                         {"dq.builtins", 50},
                                         {"xmit.user", 50},
                                         {"lease", 50},
                                         {"fsm", 3}}));
  auto only =
      parseWith("ros2_control", "    threads: {cyclone_priority: 0, cyclone: {recv: 70}}\n");
  ASSERT_TRUE(only.ok()) << only.error();
  EXPECT_EQ(only->threads.cyclone, (Threads{{"recv", 70}}));
}

TEST(DdsHalConfig, CycloneThreadsRejectsMalformedInput) {
  const std::pair<const char*, const char*> bad[] = {
      {"    threads: {cyclone: [recv, tev]}\n", "must be a map of Cyclone thread name"},
      {"    threads: {cyclone: 78}\n", "must be a map of Cyclone thread name"},
      {"    threads: {cyclone: {receive: 70}}\n", "unknown Cyclone thread 'receive'"},
      {"    threads: {cyclone: {recvUC: 70}}\n", "Cyclone 0.10 does not accept 'recvUC'"},
      {"    threads: {cyclone: {tev: 100}}\n", "must be in [0, 99]"},
      {"    threads: {cyclone: {tev: -1}}\n", "must be in [0, 99]"},
      {"    threads: {cyclone: {tev: high}}\n", "hal.dds.threads.cyclone.tev"},
      {"    threads: {cyclone_priority: 100}\n", "must be in [0, 99]"},
      {"    threads: {cyclone_priority: realtime}\n", "hal.dds.threads.cyclone_priority"},
  };
  for (const auto& [yaml, message] : bad) {
    auto r = parseWith("unitree_hg", yaml);
    ASSERT_FALSE(r.ok()) << yaml;
    EXPECT_NE(r.error().find(message), std::string::npos) << yaml << " -> " << r.error();
    EXPECT_NE(r.error().find("/tmp/dds-test.yaml:"), std::string::npos) << r.error();
  }
  auto unknown = parseWith("unitree_hg", "    threads: {cyclone: {receive: 70}}\n");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("recv, tev, dq.builtins"), std::string::npos)
      << "the message lists the names Cyclone accepts: " << unknown.error();
}

TEST(DdsHalConfig, UnknownKeyNamesPathAndLine) {
  auto r = parseWith("drift_native", "    state_timeout: 5\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("hal.dds.state_timeout"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("/tmp/dds-test.yaml:"), std::string::npos) << r.error();
}

TEST(DdsHalConfig, RejectsBadValues) {
  EXPECT_FALSE(parseWith("unitree_go", "    unitree:\n      motor_index: [0, 1, 20]\n").ok());
  EXPECT_FALSE(parseWith("unitree_go", "    unitree:\n      motor_index: [0, 0, 1]\n").ok());
  EXPECT_FALSE(parseWith("unitree_go", "    unitree:\n      motor_index: [0, 1]\n").ok());
  EXPECT_FALSE(parseWith("drift_native", "    ros2:\n      controller: x\n").ok());
  EXPECT_FALSE(parseWith("ros2_control", "    ros2:\n      command_joints: [j0, j1]\n").ok());
  EXPECT_FALSE(
      parseWith("drift_native", "    qos:\n      command: {reliability: sometimes}\n").ok());
  EXPECT_FALSE(parseWith("drift_native", "    topics: {command: a, state: a}\n").ok());
  auto e = parseWith("drift_native", "    profile_typo: 1\n");
  ASSERT_FALSE(e.ok());
  Spec s;
  s.state_timeout_ms = 0;
  auto zero = config::parseConfig(test::makeYaml(s), "/tmp/dds-test.yaml");
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().find("hal.dds.state_timeout_ms"), std::string::npos) << zero.error();
}

TEST(DdsHalConfig, TooManyJointsForUnitreeGo) {
  Spec s;
  s.profile = "unitree_go";
  s.names.clear();
  for (int i = 0; i < 21; ++i)
    s.names.push_back("j" + std::to_string(i));
  auto r = config::parseConfig(test::makeYaml(s), "/tmp/dds-test.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("20 motor slots"), std::string::npos) << r.error();
}

TEST(DdsHalConfig, MissingCycloneConfigFileFailsAtConfigure) {
  Spec s;
  s.domain = 60;
  auto y = test::makeYaml(s);
  y.replace(y.find(test::loopbackXml()), test::loopbackXml().size(), "/nonexistent/cyclone.xml");
  auto cfg = config::parseConfig(y, "/tmp/dds-test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  auto hal = test::makeHal(cfg.value());
  auto r = hal->configure();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/cyclone.xml"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace drift::hal

namespace drift::hal {
namespace {

// The shipped example configs load, select their profile and point at the loopback config.
TEST(DdsExampleConfigs, LoadAndParse) {
  const std::string src = DRIFT_DDS_SOURCE_DIR;
  const std::pair<const char*, WireProfileKind> files[] = {
      {"config/dds-unitree-g1.yaml", WireProfileKind::kUnitreeHg},
      {"config/dds-ros2.yaml", WireProfileKind::kRos2Control},
      {"config/dds-ros2-gripper.yaml", WireProfileKind::kRos2Control},
      {"config/dds-native.yaml", WireProfileKind::kDriftNative}};
  for (const auto& [file, kind] : files) {
    auto cfg = config::loadConfig(src + "/" + file);
    ASSERT_TRUE(cfg.ok()) << cfg.error();
    auto d = test::ddsSection(cfg.value());
    ASSERT_TRUE(d.ok()) << d.error();
    EXPECT_EQ(d->profile, kind) << file;
    EXPECT_NE(d->participant.config_file.find("tests/dds/cyclonedds-loopback.xml"),
              std::string::npos)
        << "examples must not talk to a real network by default: " << file;
  }
}

}  // namespace
}  // namespace drift::hal
