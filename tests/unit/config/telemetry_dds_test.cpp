// telemetry.dds: defaults, topic names and switches, and the strict errors (file:line:col and
// key path) of a malformed section.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "config/config.hpp"
#include "tests/support/test_config.hpp"

namespace drift::config {
namespace {

int lineOf(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  if (at == std::string::npos) return 0;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

std::string withTelemetry(const std::string& telemetry) {
  return test::smallConfigYaml() + "telemetry:\n" + telemetry;
}

// The small config with hal.type dds (ros2_control on domain 5): its state topic is
// rt/joint_states.
std::string withDdsHal(const std::string& telemetry) {
  std::string y = test::smallConfigYaml();
  const std::string sim = "hal:\n  type: sim\n";
  y.replace(y.find(sim), sim.size(),
            "hal:\n  type: dds\n  dds: {profile: ros2_control, domain_id: 5}\n");
  return y + "telemetry:\n" + telemetry;
}

TEST(TelemetryDds, AbsentMeansNoDdsTelemetry) {
  auto c = parseConfig(test::smallConfigYaml(), "s.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_FALSE(c->telemetry.dds.has_value());
}

TEST(TelemetryDds, DefaultsPublishStatusAndDiagnosticsOnly) {
  auto c = parseConfig(withTelemetry("  dds: {domain_id: 9}\n"), "/cfg/s.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  ASSERT_TRUE(c->telemetry.dds.has_value());
  const DdsTelemetryConfig& t = *c->telemetry.dds;
  EXPECT_EQ(t.participant.domain_id, 9U);
  EXPECT_EQ(t.participant.config_file, "");
  EXPECT_EQ(t.topics.joint_states, "") << "never into a robot's domain unless asked";
  EXPECT_EQ(t.topics.joint_commands, "");
  EXPECT_EQ(t.topics.status, "rt/drift/status");
  EXPECT_EQ(t.topics.diagnostics, "rt/diagnostics");
  EXPECT_EQ(t.frame_id, "test3");
  EXPECT_EQ(t.hardware_id, "test3");
  EXPECT_DOUBLE_EQ(t.rate_hz, 20.0);
  EXPECT_EQ(t.periodNs(), 50'000'000);
}

TEST(TelemetryDds, TopicsRenamedSwitchedOnAndOff) {
  auto c = parseConfig(withTelemetry("  dds:\n    rate_hz: 30\n    cyclonedds_config: dds.xml\n"
                                     "    hardware_id: arm-7\n    topics:\n"
                                     "      joint_states: true\n"
                                     "      joint_commands: rt/arm/commanded\n"
                                     "      status: false\n"
                                     "      diagnostics: rt/arm/diagnostics\n"),
                       "/cfg/s.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  const DdsTelemetryConfig& t = *c->telemetry.dds;
  EXPECT_EQ(t.participant.config_file, "/cfg/dds.xml");
  EXPECT_EQ(t.topics.joint_states, "rt/joint_states");
  EXPECT_EQ(t.topics.joint_commands, "rt/arm/commanded");
  EXPECT_EQ(t.topics.status, "");
  EXPECT_EQ(t.topics.diagnostics, "rt/arm/diagnostics");
  EXPECT_EQ(t.hardware_id, "arm-7");
  EXPECT_EQ(t.periodNs(), 33'333'333);
}

TEST(TelemetryDds, TheRobotsOwnTopicIsRefusedOnItsDomainOnly) {
  // rt/joint_states is what the ros2_control robot publishes on domain 5.
  const std::string same = "  dds:\n    domain_id: 5\n    topics:\n      joint_states: true\n";
  auto bad = parseConfig(withDdsHal(same), "s.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find(
                "s.yaml:" + std::to_string(lineOf(withDdsHal(same), "joint_states: true")) + ":"),
            std::string::npos)
      << bad.error();
  EXPECT_NE(bad.error().find("telemetry.dds.topics.joint_states: topic 'rt/joint_states' is the "
                             "robot's own topic on domain 5"),
            std::string::npos)
      << bad.error();
  const std::string other = "  dds:\n    domain_id: 6\n    topics:\n      joint_states: true\n";
  auto ok = parseConfig(withDdsHal(other), "s.yaml");
  EXPECT_TRUE(ok.ok()) << ok.error();
}

struct Bad {
  std::string telemetry;
  std::string key_path;
  std::string line_of;
  std::string cause;
};

TEST(TelemetryDds, MalformedSectionsNameFileLineAndKey) {
  const Bad cases[] = {
      {"  dds:\n    domain: 3\n", "telemetry.dds.domain", "domain: 3", "unknown key 'domain'"},
      {"  dds:\n    domain_id: 231\n", "telemetry.dds.domain_id", "domain_id: 231",
       "must be in [0, 230]"},
      {"  dds:\n    rate_hz: 0\n", "telemetry.dds.rate_hz", "rate_hz: 0", "must be in (0, 1000]"},
      {"  dds:\n    topics:\n      joint_state: true\n", "telemetry.dds.topics.joint_state",
       "joint_state: true", "unknown key 'joint_state'"},
      {"  dds:\n    topics:\n      status: rt//status\n", "telemetry.dds.topics.status",
       "rt//status", "is not a topic name"},
      {"  dds:\n    topics:\n      status: [a]\n", "telemetry.dds.topics.status", "[a]",
       "expected true, false or a topic name"},
      {"  dds:\n    topics:\n      status: rt/x\n      diagnostics: rt/x\n", "telemetry.dds.topics",
       "status: rt/x", "is named twice"},
      {"  dds: 3\n", "telemetry.dds", "dds: 3", "must be a map"},
  };
  for (const Bad& b : cases) {
    const std::string y = withTelemetry(b.telemetry);
    auto r = parseConfig(y, "s.yaml");
    ASSERT_FALSE(r.ok()) << y;
    const std::string want = "s.yaml:" + std::to_string(lineOf(y, b.line_of)) + ":";
    EXPECT_EQ(r.error().rfind(want, 0), 0U) << r.error() << "\nwant prefix " << want;
    EXPECT_NE(r.error().find(": " + b.key_path + ": "), std::string::npos) << r.error();
    EXPECT_NE(r.error().find(b.cause), std::string::npos) << r.error();
  }
}

}  // namespace
}  // namespace drift::config
