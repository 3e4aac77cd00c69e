#include "config/config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "tests/support/test_config.hpp"

namespace drift::config {
namespace {

TEST(Config, ShippedDefaultConfigRunsTheBuiltinWorker) {
  auto c = loadConfig(test::sourceDir() + "/config/sim.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->hal.type, "sim");
  EXPECT_EQ(c->policy.source, "builtin");
  EXPECT_TRUE(c->policy.builtin.has_value());
}

TEST(Config, ShippedTrajectoryConfigLoads) {
  auto c = loadConfig(test::sourceDir() + "/config/sim-trajectory.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->robot.joints.size(), 6U);
  EXPECT_EQ(c->queue.dims, 6U);
  EXPECT_EQ(c->queue.horizon, 40U);
  EXPECT_DOUBLE_EQ(c->rates.motorHz(), 1000.0);
  EXPECT_EQ(c->rates.tickPeriodNs(), 1'000'000);
  EXPECT_EQ(c->hal.type, "sim");
  EXPECT_EQ(c->policy.source, "trajectory");
  EXPECT_EQ(c->queue.mode, 0600U);
  EXPECT_EQ(c->executor.interpolation, Interpolation::kLinear);
  EXPECT_EQ(c->executor.underrun, UnderrunPolicy::kDecelerate);
  EXPECT_EQ(c->resolvePath(c->policy.trajectory.file),
            test::sourceDir() + "/config/trajectories/sim_reach.csv");
}

TEST(Config, SmallConfigDefaults) {
  const Config c = test::smallConfig();
  EXPECT_EQ(c.rt.priority, 80);
  EXPECT_FALSE(c.rt.enforce);
  EXPECT_EQ(c.queue.capacity, 4U);
  EXPECT_EQ(c.executor.late_chunk, LateChunkPolicy::kAccept);
  EXPECT_EQ(c.executor.overrun_limit, 3U);
  EXPECT_DOUBLE_EQ(c.robot.joints[2].position_max, 1.0);
  EXPECT_DOUBLE_EQ(c.robot.joints[0].acceleration_max, 0.0);
}

TEST(Config, StopModeDefaultsToDampAndTakesHoldThenDamp) {
  auto d = loadConfig(test::sourceDir() + "/config/sim-trajectory.yaml");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->executor.stop_mode, StopMode::kDamp);
  EXPECT_DOUBLE_EQ(d->executor.stop_hold_s, 2.0);
  std::ifstream in(test::sourceDir() + "/config/sim-trajectory.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string y = ss.str();
  const auto at = y.find("executor:\n");
  ASSERT_NE(at, std::string::npos);
  y.insert(at + 10, "  stop_mode: hold_then_damp\n  stop_hold_s: 1.5\n");
  auto c = parseConfig(y, test::sourceDir() + "/config/sim-trajectory.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->executor.stop_mode, StopMode::kHoldThenDamp);
  EXPECT_DOUBLE_EQ(c->executor.stop_hold_s, 1.5);
  EXPECT_STREQ(toString(StopMode::kHoldThenDamp), "hold_then_damp");
  y.replace(y.find("hold_then_damp"), 14, "limp");
  auto bad = parseConfig(y, test::sourceDir() + "/config/sim-trajectory.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("executor.stop_mode"), std::string::npos) << bad.error();
}

TEST(Config, MissingFileNamesPathAndErrno) {
  auto c = loadConfig("/nonexistent/drift.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("/nonexistent/drift.yaml"), std::string::npos);
  EXPECT_NE(c.error().find("No such file"), std::string::npos);
}

struct Malformed {
  const char* name;
  std::string from;  // text replaced in the valid config
  std::string to;
  std::string expect_key;  // key path the error must name
  int expect_line;         // 1-based line the error must name
};

class MalformedConfig : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedConfig, ErrorNamesKeyPathAndLine) {
  const Malformed& m = GetParam();
  std::string yaml = test::smallConfigYaml();
  const auto pos = yaml.find(m.from);
  ASSERT_NE(pos, std::string::npos) << m.from;
  yaml.replace(pos, m.from.size(), m.to);
  auto c = parseConfig(yaml, "bad.yaml");
  ASSERT_FALSE(c.ok()) << m.name;
  const std::string& e = c.error();
  EXPECT_NE(e.find(m.expect_key), std::string::npos) << m.name << ": " << e;
  const std::string line = "bad.yaml:" + std::to_string(m.expect_line) + ":";
  EXPECT_EQ(e.rfind(line, 0), 0U) << m.name << ": expected '" << line << "' in: " << e;
}

// Line numbers refer to smallConfigYaml(): robot(1) name(2) joints(3) a(4) b(5) c(6) rates(7)
// queue(8) executor(9) interpolation(10) underrun(11) overrun_limit(12) (13 blank) hal(14)
// type(15) sim(16) policy(17).
INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedConfig,
    ::testing::Values(
        Malformed{"unknown_key", "underrun: hold", "underrun: hold\n  undrrun: hold",
                  "executor.undrrun", 12},
        Malformed{"unknown_root_key", "rates:", "ratez: 1\nrates:", "ratez", 7},
        Malformed{"missing_required", "kp: 50.0, ", "", "robot.joints[2]", 6},
        Malformed{"wrong_type", "action_hz: 50", "action_hz: fast", "rates.action_hz", 7},
        Malformed{"out_of_range", "ticks_per_step: 10", "ticks_per_step: 0", "rates.ticks_per_step",
                  7},
        Malformed{"bad_enum", "interpolation: linear", "interpolation: quintic",
                  "executor.interpolation", 10},
        Malformed{"limits_reversed", "position_limits: [-1.0, 1.0]", "position_limits: [1.0, -1.0]",
                  "robot.joints[2].position_limits", 6},
        Malformed{"duplicate_joint", "{name: b,", "{name: a,", "robot.joints[1]", 5},
        Malformed{"negative_gain", "kd: 2.0}", "kd: -2.0}", "robot.joints[2].kd", 6},
        Malformed{"world_readable_shm", "capacity: 4}", "capacity: 4, mode: 0666}", "queue.mode",
                  8},
        Malformed{"capacity_too_small", "capacity: 4}", "capacity: 3}", "queue.capacity", 8},
        Malformed{"dims_mismatch", "capacity: 4}", "capacity: 4, dims: 7}", "queue.dims", 8},
        Malformed{"bad_shm_name", "shm_name: /drift-test", "shm_name: drift/test", "queue.shm_name",
                  8},
        Malformed{"initial_outside_limits", "initial_position: [0.0, 0.0, 0.0]",
                  "initial_position: [0.0, 0.0, 3.0]", "hal.sim.initial_position", 16},
        Malformed{"initial_wrong_count", "initial_position: [0.0, 0.0, 0.0]",
                  "initial_position: [0.0, 0.0]", "hal.sim.initial_position", 16},
        Malformed{"bad_hal_type", "type: sim", "type: ethercat", "hal.type", 15},
        Malformed{"hal_section_missing", "type: sim", "type: can", "hal", 15},
        Malformed{"bad_source", "source: external", "source: magic", "policy.source", 17},
        Malformed{"trajectory_without_section", "source: external", "source: trajectory", "policy",
                  17},
        Malformed{"not_a_number", "velocity_limit: 1.0", "velocity_limit: .nan",
                  "robot.joints[2].velocity_limit", 6},
        Malformed{"priority_range", "rates:", "rt: {priority: 120}\nrates:", "rt.priority", 7},
        Malformed{"syntax_error", "queue: {shm_name", "queue: {shm_name: [", "YAML syntax error",
                  8}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Config, RootMustBeMap) {
  auto c = parseConfig("- 1\n- 2\n", "list.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("must be a YAML map"), std::string::npos) << c.error();
}

TEST(Config, EmptyDocumentIsRejected) {
  auto c = parseConfig("", "empty.yaml");
  ASSERT_FALSE(c.ok());
}

TEST(Config, OctalModeIsParsed) {
  std::string yaml = test::smallConfigYaml();
  yaml.replace(yaml.find("capacity: 4}"), 12, "capacity: 4, mode: 0660}");
  auto c = parseConfig(yaml, "mode.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->queue.mode, 0660U);
}

}  // namespace
}  // namespace drift::config
