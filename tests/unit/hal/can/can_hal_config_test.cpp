// hal.can parsing: the example configs, the mapping fields, errors naming key and line, and the
// bus-load check that rejects an infeasible layout.
#include "hal/can/can_hal_config.hpp"

#include <gtest/gtest.h>

#include "can_harness.hpp"

namespace drift::hal {
namespace {

using test::mitYaml;
using test::replaceAll;

Result<CanHalConfig> parse(const std::string& yaml) {
  auto cfg = config::parseConfig(yaml, "/cfg/robot.yaml");
  if (!cfg) return makeError(cfg.error());
  if (!cfg->hal.can) return makeError("no hal.can section");
  return *cfg->hal.can;
}

std::string exampleFile(const std::string& name) {
  return test::readFile(test::sourcePath("config/" + name));
}

TEST(CanHalConfig, ParsesTheMitExample) {
  auto c = parse(exampleFile("can-mit.yaml"));
  ASSERT_TRUE(c) << c.error();
  ASSERT_EQ(c->buses.size(), 2U);
  EXPECT_EQ(c->buses[1].interface, "mock:/tmp/drift-can-mit-bus1.sock");
  ASSERT_EQ(c->motors.size(), 7U);
  EXPECT_DOUBLE_EQ(c->motor_hz, 500.0);
  const CanMotorConfig& j2 = c->motors[1];
  EXPECT_EQ(j2.joint, "j2");
  EXPECT_EQ(j2.joint_index, 1U);
  EXPECT_EQ(j2.bus, 0U);
  EXPECT_EQ(j2.id, 2U);
  EXPECT_EQ(j2.direction, -1);
  EXPECT_DOUBLE_EQ(j2.range.t_max, 18.0);
  EXPECT_DOUBLE_EQ(j2.reply_timeout_s, 0.020);
  EXPECT_DOUBLE_EQ(c->motors[3].zero_offset, 0.1);
  EXPECT_DOUBLE_EQ(c->motors[6].range.t_max, 24.8);  // ak70-10 (CubeMars AK manual)
  EXPECT_EQ(c->motors[6].reply_id, 0U);              // cheetah6: answers on id 0
  EXPECT_EQ(c->fault_state, CanFaultState::kDamp);
  EXPECT_EQ(c->bus_off_recovery, BusOffRecovery::kLatch);
}

TEST(CanHalConfig, ParsesTheCia402Example) {
  auto c = parse(exampleFile("can-cia402.yaml"));
  ASSERT_TRUE(c) << c.error();
  ASSERT_EQ(c->motors.size(), 3U);
  EXPECT_EQ(c->motors[2].protocol, CanProtocol::kCia402);
  EXPECT_DOUBLE_EQ(c->motors[2].gear_ratio, 5.0);
  EXPECT_DOUBLE_EQ(c->motors[2].heartbeat_timeout_s, 0.3);
}

TEST(CanHalConfig, BusLoadNumbers) {
  // Worst-case stuffed classic frames: 8 bytes 135 bits, 6 bytes 115, 0 bytes (SYNC) 55.
  EXPECT_EQ(classicFrameBits(8), 135U);
  EXPECT_EQ(classicFrameBits(6), 115U);
  EXPECT_EQ(classicFrameBits(0), 55U);
  auto c = parse(exampleFile("can-mit.yaml"));
  ASSERT_TRUE(c);
  const auto loads = computeBusLoad(c.value());
  ASSERT_EQ(loads.size(), 2U);
  // bus0: 4 motors x 500 Hz x (135 + 115) bits = 500 kbit/s.
  EXPECT_DOUBLE_EQ(loads[0].frames_per_s, 4000.0);
  EXPECT_DOUBLE_EQ(loads[0].bits_per_s, 500000.0);
  EXPECT_DOUBLE_EQ(loads[0].load, 0.5);
  EXPECT_DOUBLE_EQ(loads[1].bits_per_s, 375000.0);
  auto g = parse(exampleFile("can-cia402.yaml"));
  ASSERT_TRUE(g);
  // 3 drives x 500 Hz x 3 PDOs x 115 + 3 x 10 Hz x 63 (heartbeat, 65 bits) + 500 Hz x 55 (SYNC).
  EXPECT_DOUBLE_EQ(computeBusLoad(g.value())[0].bits_per_s,
                   3 * 500.0 * 3 * 115 + 3 * 10.0 * 65 + 500.0 * 55);
}

TEST(CanHalConfig, RejectsAnOverloadedBusWithTheNumbers) {
  std::string y = mitYaml();
  replaceAll(y, "ticks_per_step: 10 ", "ticks_per_step: 20 ");  // 1 kHz
  auto c = parse(y);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("hal.can.buses[0]: bus 'bus0'"), std::string::npos) << c.error();
  EXPECT_NE(c.error().find("8000 frames/s at 1000 Hz"), std::string::npos) << c.error();
  EXPECT_NE(c.error().find("= 100.0% of 1000 kbit/s (max_load 80.0%)"), std::string::npos)
      << c.error();
  // bus1 (3 motors, 75%) alone would fit: moving one motor over is the fix the message suggests.
  replaceAll(y, "{joint: j4, bus: bus0", "{joint: j4, bus: bus1");
  auto moved = parse(y);
  ASSERT_FALSE(moved);
  EXPECT_NE(moved.error().find("bus 'bus1'"), std::string::npos) << moved.error();
  // At 500 kbit/s even 500 Hz does not fit on bus0.
  std::string slow = mitYaml();
  replaceAll(slow, "bus0.sock\", bitrate: 1000000", "bus0.sock\", bitrate: 500000");
  auto s = parse(slow);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("over capacity"), std::string::npos) << s.error();
}

TEST(CanHalConfig, FaultReactionQuickStopStuckEncoderAndTemperatureKeys) {
  std::string y = mitYaml();
  replaceAll(y, "fault_state: damp ", "fault_state: quick_stop_then_hold ");
  replaceAll(y, "reply_timeout_ms: 20 ",
             "quick_stop: {standstill_velocity: 0.05, timeout_ms: 500}\n"
             "    stuck_encoder: {motion: 0.3, time_ms: 40}\n"
             "    fault_reset_on_start: true\n    max_position_step: 0.25\n"
             "    models: {hot: {p_max: 12.5, v_max: 50, t_max: 18, kp_max: 500, kd_max: 5, "
             "reply: damiao8, temp_warn_c: 60, temp_fault_c: 75}}\n    reply_timeout_ms: 20 ");
  auto r = parse(y);
  ASSERT_TRUE(r) << r.error();
  const auto& c = r.value();
  EXPECT_EQ(c.fault_state, config::CanFaultState::kQuickStopThenHold);
  EXPECT_DOUBLE_EQ(c.quick_stop.standstill_velocity, 0.05);
  EXPECT_DOUBLE_EQ(c.quick_stop.timeout_s, 0.5);
  EXPECT_DOUBLE_EQ(c.stuck_encoder.motion, 0.3);
  EXPECT_DOUBLE_EQ(c.stuck_encoder.time_s, 0.04);
  EXPECT_TRUE(c.fault_reset_on_start);
  EXPECT_DOUBLE_EQ(c.max_position_step, 0.25);
  // Defaults elsewhere: the built-in models warn at 80 and fault at 100 degC.
  EXPECT_DOUBLE_EQ(c.motors[0].range.temp_warn_c, 80.0);
  EXPECT_DOUBLE_EQ(c.motors[0].range.temp_fault_c, 100.0);
  auto d = parse(mitYaml());
  ASSERT_TRUE(d) << d.error();
  EXPECT_EQ(d.value().fault_state, config::CanFaultState::kDamp);
  EXPECT_FALSE(d.value().fault_reset_on_start);
  EXPECT_DOUBLE_EQ(d.value().quick_stop.timeout_s, 2.0);
}

TEST(CanHalConfig, KeepAliveDefaultsToOneMotorPeriodAndIsBounded) {
  auto d = parse(mitYaml());
  ASSERT_TRUE(d) << d.error();
  EXPECT_DOUBLE_EQ(d.value().keepalive_s, 1.0 / d.value().motor_hz);
  std::string y = mitYaml();
  replaceAll(y, "reply_timeout_ms: 20 ", "keepalive_ms: 0\n    reply_timeout_ms: 20 ");
  auto off = parse(y);
  ASSERT_TRUE(off) << off.error();
  EXPECT_DOUBLE_EQ(off.value().keepalive_s, 0.0);
  replaceAll(y, "keepalive_ms: 0", "keepalive_ms: 250");
  auto bad = parse(y);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("keepalive_ms"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("[0, 100] ms"), std::string::npos) << bad.error();
}

TEST(CanHalConfig, ErrorsNameTheKeyAndLine) {
  struct Case {
    std::string from, to, want;
  };
  const Case cases[] = {
      {"model: ak80-9}", "model: ak80-9, colour: red}", "unknown key 'colour'"},
      {"{joint: j3, bus: bus0, id: 3, protocol: mit, model: ak80-9}",
       "{joint: j3, bus: bus0, id: 3, protocol: mit, model: ak81-9}",
       "unknown motor model 'ak81-9'"},
      {"{joint: j3, bus: bus0, id: 3,", "{joint: j3, bus: bus0, id: 2,",
       "id 2 is used twice on bus 'bus0'"},
      {"{joint: j3, bus: bus0", "{joint: j9, bus: bus0", "no robot joint named 'j9'"},
      {"{joint: j3, bus: bus0", "{joint: j3, bus: bus7", "no bus named 'bus7'"},
      {"{joint: j3, bus: bus0", "{joint: j2, bus: bus0", "joint 'j2' is mapped to two motors"},
      {"protocol: mit, model: ak70-10, direction: -1}",
       "protocol: mit, model: ak70-10, direction: 2}", "must be 1 or -1"},
      {"reply_timeout_ms: 20 ", "reply_timeout_ms: 3 ", "at least two motor periods"},
      {"fault_state: damp ", "fault_state: limp ",
       "'limp' is not one of: damp, disable, hold, quick_stop_then_hold"},
      {"reply_timeout_ms: 20 ", "max_position_step: 0\n    reply_timeout_ms: 20 ",
       "must be in (0, 10] rad"},
      {"reply_timeout_ms: 20 ", "quick_stop: {timeout_ms: 5}\n    reply_timeout_ms: 20 ",
       "must be in [10, 60000] ms"},
      {"reply_timeout_ms: 20 ", "stuck_encoder: {motion: -1}\n    reply_timeout_ms: 20 ",
       "must be >= 0 rad (0 = off)"},
      {"reply_timeout_ms: 20 ",
       "models: {hot: {p_max: 12.5, v_max: 50, t_max: 18, kp_max: 500, kd_max: 5, temp_warn_c: "
       "90, temp_fault_c: 80}}\n    reply_timeout_ms: 20 ",
       "must be above temp_warn_c"},
      {"effort_limit: 18.0, kp: 60.0, kd: 1.5}\n    - {name: j2",
       "effort_limit: 19.0, kp: 60.0, kd: 1.5}\n    - {name: j2",
       "effort_limit exceeds the torque range of model 'ak80-9'"},
  };
  for (const auto& c : cases) {
    std::string y = mitYaml();
    ASSERT_NE(y.find(c.from), std::string::npos) << c.from;
    replaceAll(y, c.from, c.to);
    auto r = parse(y);
    ASSERT_FALSE(r) << c.to;
    EXPECT_NE(r.error().find(c.want), std::string::npos) << r.error();
    EXPECT_NE(r.error().find("/cfg/robot.yaml:"), std::string::npos) << r.error();
    EXPECT_NE(r.error().find("hal.can"), std::string::npos) << r.error();
  }
  std::string y = mitYaml();
  replaceAll(y, "      - {joint: j7, bus: bus1, id: 7, protocol: mit, model: ak70-10}\n", "");
  auto r = parse(y);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("robot joint 'j7' has no motor in hal.can.motors"), std::string::npos)
      << r.error();
}

}  // namespace
TEST(CanHalConfig, DamiaoMotorsNeverUseMasterIdZero) {
  std::string y = test::mitYaml(
      "    models:\n      dmx: {p_max: 12.5, v_max: 50.0, t_max: 25.0, kp_max: 500.0, kd_max: 5.0, "
      "reply: damiao8}\n",
      "dmx");
  auto c = config::parseConfig(y, "/x/y.yaml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->hal.can->motors[6].reply_id, 7U + 0x10U);
  test::replaceAll(y, "model: dmx}", "model: dmx, reply_id: 0}");
  auto bad = config::parseConfig(y, "/x/y.yaml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("reply_id"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("must not use Master ID 0x00"), std::string::npos) << bad.error();
}

}  // namespace drift::hal
