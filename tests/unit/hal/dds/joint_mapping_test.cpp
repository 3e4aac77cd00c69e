// By-name joint mapping (ros2_control) and by-slot mapping (Unitree): JointNameMap itself,
// activation against robots that miss or add a joint, and the encoded wire samples.

#include <gtest/gtest.h>

#include <cstring>

#include "comms/dds/crc32.hpp"
#include "hal/dds/joint_name_map.hpp"
#include "hal/dds/wire_profile.hpp"
#include "ros2_msgs.h"
#include "tests/unit/hal/dds/dds_test_support.hpp"
#include "unitree_go.h"
#include "unitree_hg.h"

namespace drift::hal {
namespace {

using test::PeerRunner;
using test::Spec;

TEST(JointNameMap, MapsByNameIgnoringOrder) {
  auto m = JointNameMap::build({"a", "b", "c"}, {"c", "a", "b"});
  ASSERT_TRUE(m.ok()) << m.error();
  EXPECT_EQ(m->wireIndex(0), 1U);
  EXPECT_EQ(m->wireIndex(1), 2U);
  EXPECT_EQ(m->wireIndex(2), 0U);
  EXPECT_TRUE(m->sameWire({"c", "a", "b"}));
  EXPECT_FALSE(m->sameWire({"a", "b", "c"}));
}

TEST(JointNameMap, MissingExtraAndDuplicateNamesAreErrors) {
  auto missing = JointNameMap::build({"a", "b", "c"}, {"a", "b"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("missing from the message: c"), std::string::npos)
      << missing.error();
  auto extra = JointNameMap::build({"a", "b"}, {"b", "x", "a"});
  ASSERT_FALSE(extra.ok());
  EXPECT_NE(extra.error().find("not configured (extra): x"), std::string::npos) << extra.error();
  // Allowed extras are listed in message order; the mapping skips them.
  auto subset = JointNameMap::build({"a", "b"}, {"y", "b", "x", "a"}, true);
  ASSERT_TRUE(subset.ok()) << subset.error();
  EXPECT_EQ(subset->wireIndex(0), 3U);
  EXPECT_EQ(subset->wireIndex(1), 1U);
  EXPECT_EQ(subset->extras(), (std::vector<std::string>{"y", "x"}));
  auto dup = JointNameMap::build({"a", "b"}, {"a", "a", "b"});
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error().find("more than once"), std::string::npos) << dup.error();
}

std::string activationError(const Spec& hal_spec, const Spec& peer_spec) {
  const auto hal_cfg = test::makeConfig(hal_spec);
  const auto peer_cfg = test::makeConfig(peer_spec);
  PeerRunner peer(peer_cfg, PeerOptions{});
  auto hal = test::makeHal(hal_cfg);
  EXPECT_TRUE(hal->configure().ok());
  auto r = hal->activate();
  return r.ok() ? std::string() : r.error();
}

TEST(Ros2Activation, MissingJointIsAnActivationError) {
  test::useLoopbackEnv();
  Spec h;
  h.profile = "ros2_control";
  h.domain = 50;
  h.names = {"a", "b", "c"};
  Spec p = h;
  p.names = {"a", "b"};
  const std::string err = activationError(h, p);
  EXPECT_NE(err.find("missing from the message: c"), std::string::npos) << err;
}

TEST(Ros2Activation, ExtraJointIsIgnoredAndCounted) {
  test::useLoopbackEnv();
  Spec h;
  h.profile = "ros2_control";
  h.domain = 51;
  h.names = {"a", "b"};
  Spec p = h;
  p.names = {"a", "b", "z"};
  const auto hal_cfg = test::makeConfig(h);
  PeerRunner peer(test::makeConfig(p), PeerOptions{});
  auto hal = test::makeHal(hal_cfg);
  ASSERT_TRUE(hal->configure().ok());
  auto r = hal->activate();
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(hal->counters().extra_joints, 1U);
  ASSERT_TRUE(hal->deactivate().ok());
}

config::Config cfgFor(const char* profile, const std::string& extra) {
  Spec s;
  s.profile = profile;
  s.names = {"hip", "knee", "ankle"};
  s.extra = extra;
  return test::makeConfig(s);
}

Command sampleCommand() {
  Command c{};
  c.joints = 3;
  c.mode = CommandMode::kPosition;
  for (uint32_t i = 0; i < 3; ++i) {
    c.position[i] = 0.25 * (i + 1);
    c.velocity[i] = 0.5 * (i + 1);
    c.effort[i] = 1.0 + i;
    c.kp[i] = 10.0 * (i + 1);
    c.kd[i] = 0.5 + i;
  }
  return c;
}

TEST(UnitreeEncoding, HgCommandUsesMotorSlotsAndValidCrc) {
  const auto cfg =
      cfgFor("unitree_hg", "    unitree:\n      motor_index: [12, 3, 30]\n      mode_pr: 1\n");
  auto dds = test::ddsSection(cfg);
  ASSERT_TRUE(dds.ok()) << dds.error();
  auto prof = makeWireProfile(dds.value(), cfg.robot);
  const auto* m = static_cast<const unitree_hg_msg_dds__LowCmd_*>(
      prof->encodeCommand(sampleCommand(), CommandMeta{}));
  const uint32_t slot[3] = {12, 3, 30};
  for (uint32_t i = 0; i < 3; ++i) {
    const auto& mc = m->motor_cmd[slot[i]];
    EXPECT_EQ(mc.mode, 1);
    EXPECT_FLOAT_EQ(mc.q, static_cast<float>(0.25 * (i + 1)));
    EXPECT_FLOAT_EQ(mc.dq, static_cast<float>(0.5 * (i + 1)));
    EXPECT_FLOAT_EQ(mc.tau, static_cast<float>(1.0 + i));
    EXPECT_FLOAT_EQ(mc.kp, static_cast<float>(10.0 * (i + 1)));
    EXPECT_FLOAT_EQ(mc.kd, static_cast<float>(0.5 + i));
  }
  EXPECT_EQ(m->motor_cmd[0].mode, 0) << "unused slots stay disabled";
  EXPECT_EQ(m->mode_pr, 1);
  EXPECT_EQ(m->crc, comms::dds::unitreeCrc(*m));
}

TEST(UnitreeEncoding, GoCommandHeaderStopValuesAndCrc) {
  const auto cfg = cfgFor("unitree_go", "    unitree:\n      motor_index: [0, 1, 2]\n");
  auto dds = test::ddsSection(cfg);
  ASSERT_TRUE(dds.ok()) << dds.error();
  auto prof = makeWireProfile(dds.value(), cfg.robot);
  Command c = sampleCommand();
  c.mode = CommandMode::kDamp;
  const auto* m =
      static_cast<const unitree_go_msg_dds__LowCmd_*>(prof->encodeCommand(c, CommandMeta{}));
  EXPECT_EQ(m->head[0], 0xFE);
  EXPECT_EQ(m->head[1], 0xEF);
  EXPECT_EQ(m->level_flag, 0xFF);
  EXPECT_EQ(m->motor_cmd[1].mode, 0x01);
  EXPECT_FLOAT_EQ(m->motor_cmd[1].kp, 0.0F) << "damp sends kd only";
  EXPECT_FLOAT_EQ(m->motor_cmd[1].kd, 1.5F);
  EXPECT_FLOAT_EQ(m->motor_cmd[10].q, 2.146e9F) << "unused Go slots carry PosStopF";
  EXPECT_FLOAT_EQ(m->motor_cmd[10].dq, 16000.0F);
  EXPECT_EQ(m->crc, comms::dds::unitreeCrc(*m));
}

TEST(UnitreeEncoding, StateDecodeRejectsFlippedBit) {
  const auto cfg = cfgFor("unitree_hg", "");
  auto dds = test::ddsSection(cfg);
  ASSERT_TRUE(dds.ok());
  auto robot_side = makeWireProfile(dds.value(), cfg.robot);
  auto daemon_side = makeWireProfile(dds.value(), cfg.robot);
  RobotState s{};
  s.joints = 3;
  s.position = {0.1, 0.2, 0.3};
  StateMeta meta;
  meta.source_stamp_ns = 5'000'000'000;
  unitree_hg_msg_dds__LowState_ st;
  std::memcpy(&st, robot_side->encodeState(s, meta, Injection::kNone), sizeof(st));
  RobotState out{};
  StateMeta om;
  ASSERT_EQ(daemon_side->decodeState(&st, out, om), Verdict::kOk);
  EXPECT_NEAR(out.position[2], 0.3, 1e-6);
  EXPECT_EQ(om.source_stamp_ns, 5'000'000'000);
  reinterpret_cast<uint8_t*>(&st)[100] ^= 0x08;  // somewhere in motor_state
  EXPECT_EQ(daemon_side->decodeState(&st, out, om), Verdict::kBadCrc);
}

TEST(Ros2Encoding, CommandFollowsControllerJointOrder) {
  const auto cfg =
      cfgFor("ros2_control",
             "    ros2:\n      controller: arm_ctrl\n      command_joints: [ankle, hip, knee]\n");
  auto dds = test::ddsSection(cfg);
  ASSERT_TRUE(dds.ok()) << dds.error();
  EXPECT_EQ(dds->command_topic, "rt/arm_ctrl/commands");
  EXPECT_EQ(dds->state_topic, "rt/joint_states");
  auto prof = makeWireProfile(dds.value(), cfg.robot);
  const auto* m = static_cast<const std_msgs_msg_dds__Float64MultiArray_*>(
      prof->encodeCommand(sampleCommand(), CommandMeta{}));
  ASSERT_EQ(m->data._length, 3U);
  EXPECT_DOUBLE_EQ(m->data._buffer[0], 0.75);  // ankle
  EXPECT_DOUBLE_EQ(m->data._buffer[1], 0.25);  // hip
  EXPECT_DOUBLE_EQ(m->data._buffer[2], 0.50);  // knee
}

}  // namespace
}  // namespace drift::hal
