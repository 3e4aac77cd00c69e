// Feedback plausibility of the CAN HAL, through real frames on the mock bus: simulated motors
// report an impossible position / velocity / jump (SimFaultKind::kBadPosition, kBadVelocity);
// the HAL must refuse activation (bring-up) or latch the fault (run time) before any command
// with non-zero stiffness goes out, and say which joint reported which value.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "can_harness.hpp"
#include "comms/can/frame_log.hpp"

namespace drift::hal {
namespace {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;
using test::CanRig;
using test::mitYaml;

// MIT command frames (ids 1..7, 8 bytes, not special) in the candump log whose kp is > 0.
size_t stiffCommands(const CanRig& rig, const std::string& log_path, size_t* commands) {
  std::ifstream in(log_path);
  std::string line;
  size_t stiff = 0;
  while (std::getline(in, line)) {
    const auto lf = cc::parseCandump(line);
    EXPECT_TRUE(lf) << line;
    if (!lf) continue;
    const cc::Frame& f = lf->frame;
    if (f.isError() || f.rawId() < 1 || f.rawId() > rig.can.motors.size() || f.len != 8 ||
        mit::asSpecial(f))
      continue;
    const auto d = mit::unpackCommand(f, rig.can.motors[f.rawId() - 1].range);
    EXPECT_TRUE(d) << line;
    ++*commands;
    if (d && d->kp > 0.0) ++stiff;
  }
  return stiff;
}

TEST(CanFeedback, BringUpRefusesAMotorReportingAPositionOutsideItsLimits) {
  const std::string log_path = test::canTmp("frames.log");
  CanRig rig(mitYaml("    frame_log: " + log_path + "\n"));
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  for (auto& b : rig.banks) {
    b->setEpoch(0);
    b->addFault(parseSimFault("bad_position:j1:0.0:0:12.5").value());
  }
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("refusing activation"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("motor 'j1' (bus0 id 1, mit ak80-9): joint 'j1' reported position "
                           "+12.500 rad, outside [-2.500, +2.500] by more than 0.200 rad"),
            std::string::npos)
      << r.error();
  EXPECT_EQ(r.error().find("'j2'"), std::string::npos) << r.error();
  EXPECT_GT(rig.hal->counters().motors[0].implausible.load(), 0U);
  EXPECT_EQ(static_cast<CanFaultCause>(rig.hal->counters().motors[0].fault_cause.load()),
            CanFaultCause::kFeedbackPosition);
  rig.hal.reset();  // flushes the frame log
  size_t commands = 0;
  EXPECT_EQ(stiffCommands(rig, log_path, &commands), 0U);
  EXPECT_GT(test::readFile(log_path).size(), 0U);  // the bring-up frames were logged
  ::unlink(log_path.c_str());
}

TEST(CanFeedback, MarginAndVelocityFactorComeFromTheConfig) {
  // 2.6 rad on a +-2.5 rad joint is inside the default 0.2 rad margin; with 0.05 it is not.
  CanRig loose(mitYaml());
  ASSERT_TRUE(loose.error.empty()) << loose.error;
  for (auto& b : loose.banks) {
    b->setEpoch(0);
    b->setPosition(0, 0.0);
    b->addFault(parseSimFault("bad_position:j1:0.0:0:2.6").value());
  }
  EXPECT_TRUE(loose.start()) << loose.error;

  CanRig tight(mitYaml("    feedback: {position_margin: 0.05, velocity_factor: 1.5}\n"));
  ASSERT_TRUE(tight.error.empty()) << tight.error;
  EXPECT_DOUBLE_EQ(tight.can.feedback.position_margin, 0.05);
  EXPECT_DOUBLE_EQ(tight.can.feedback.velocity_factor, 1.5);
  EXPECT_DOUBLE_EQ(loose.can.feedback.position_margin, 0.2);  // the default
  for (auto& b : tight.banks) {
    b->setEpoch(0);
    b->addFault(parseSimFault("bad_position:j1:0.0:0:2.6").value());
  }
  auto r = tight.start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("position +2.600 rad"), std::string::npos) << r.error();
}

TEST(CanFeedback, RunTimeVelocityAboveTheLimitLatchesBeforeTheNextStiffCommand) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 50; ++k)
    rig.tick();
  ASSERT_FALSE(rig.hal->counters().fault_latched.load());
  // j5 (ak70-10, V +-50 rad/s, gear 1): 80 rad/s encodes as the saturated top code.
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("bad_velocity:j5:0.0:0:80.0").value());
  rig.tick();  // write() of this tick reaches the motor, its reply carries the bad velocity
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  const uint64_t before = rig.bankOf(4).stats(4).commands;
  rig.tick();  // read() sees the reply and latches; write() sends the damp safe state
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  EXPECT_EQ(rig.last_read, HalStatus::kFault);
  EXPECT_EQ(rig.bankOf(4).stats(4).commands, before + 1);
  EXPECT_EQ(static_cast<CanFaultCause>(rig.hal->counters().motors[4].fault_cause.load()),
            CanFaultCause::kFeedbackVelocity);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j5' (bus1 id 5, mit ak70-10): implausible velocity",
                            "reported velocity +50.000 rad/s, beyond 49.988 rad/s (the end of "
                            "the ak70-10 velocity range)",
                            "safe state: damp"}),
            1U);
  // The state keeps the last plausible sample, not the refused one.
  EXPECT_LT(std::abs(rig.state.velocity[4]), 49.0);
}

std::string ciaYaml() {
  std::string y = test::readFile(test::sourcePath("config/can-cia402.yaml"));
  test::replaceAll(y, "/tmp/drift-can-cia402-bus0.sock", test::canTmp("cia.sock"));
  return y;
}

TEST(CanFeedback, Cia402BringUpRefusesAnImpossiblePositionAndNeverEnables) {
  CanRig rig(ciaYaml(), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  for (auto& b : rig.banks) {
    b->setEpoch(0);
    b->addFault(parseSimFault("bad_position:z:0.0:0:-4.0").value());
  }
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("motor 'z' (bus0 node 3, cia402): joint 'z' reported position "
                           "-4.000 rad, outside [-1.500, +1.500]"),
            std::string::npos)
      << r.error();
  rig.pump();
  EXPECT_NE(rig.banks[0]->driveState(2), cia::DriveState::kOperationEnabled);
}

TEST(CanCia402, BringUpNamesTheSdoAbortCode) {
  CanRig rig(ciaYaml(), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  for (auto& b : rig.banks) {
    b->setEpoch(0);
    b->addFault(parseSimFault("sdo_abort:y:0.0:0:" + std::to_string(0x06010002)).value());
  }
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("motor 'y' (bus0 node 2, cia402) refused modes of operation = CSP "
                           "(SDO 0x6060): abort code 0x06010002 (attempt to write a read only "
                           "object)"),
            std::string::npos)
      << r.error();
  EXPECT_EQ(r.error().find("did not acknowledge"), std::string::npos) << r.error();
  EXPECT_STREQ(cia::sdoAbortText(0x06090030),
               "invalid value for parameter (value range of parameter exceeded)");
  EXPECT_STREQ(cia::sdoAbortText(0x12345678), "unknown abort code");
}

TEST(CanFeedback, Cia402RunTimeJumpLatchesAndIsLoggedOnce) {
  CanRig rig(ciaYaml(), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 50; ++k)
    rig.tick();
  ASSERT_FALSE(rig.hal->counters().fault_latched.load());
  // x rests near 0: 1.0 rad inside [-3, 3] but 1.0 rad in one 2 ms period is no motion.
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("bad_position:x:0.0:0:1.0").value());
  for (int k = 0; k < 20; ++k)
    rig.tick();
  const auto& c = rig.hal->counters();
  EXPECT_TRUE(c.fault_latched.load());
  EXPECT_EQ(static_cast<CanFaultCause>(c.motors[0].fault_cause.load()),
            CanFaultCause::kFeedbackJump);
  EXPECT_EQ(c.motors[0].faults.load(), 1U);
  EXPECT_EQ(rig.countLines(
                {"FAULT motor 'x'", "implausible position jump", "position jumped by +1.000 rad"}),
            1U);
  EXPECT_NEAR(rig.state.position[0], 0.0, 0.05);
}

// The gap between the end of bring-up and the executor's first tick (7-17 ms usually, up to
// 71 ms seen on a loaded machine) is reproduced exactly with the manual clock: 200 start-ups with
// gaps from 0 to 99.5 ms (past the 20 ms reply timeout of the example) must show no reply
// timeout at tick 0 or after, and every motor must answer the first command.
TEST(CanStartUp, NoReplyTimeoutAtTheFirstTicksWhateverTheStartUpGap) {
  uint64_t timeouts = 0, missed = 0;
  for (int k = 0; k < 200; ++k) {
    CanRig rig(mitYaml());
    ASSERT_TRUE(rig.error.empty()) << rig.error;
    ASSERT_TRUE(rig.start()) << rig.error;
    const int64_t gap_ns = int64_t{k} * 500'000;
    rig.clock.advance(gap_ns);
    rig.pump();  // the motors live through the gap (their watchdog may trip)
    for (int t = 0; t < 4; ++t) {
      const HalStatus st = rig.tick();
      EXPECT_NE(st, HalStatus::kFault) << "gap " << gap_ns / 1000 << " us, tick " << t;
    }
    for (uint32_t i = 0; i < rig.cmd.joints; ++i) {
      timeouts += rig.hal->counters().motors[i].timeouts.load();
      missed += rig.hal->counters().motors[i].missed_replies.load();
    }
    EXPECT_EQ(rig.hal->counters().faults.load(), 0U) << "gap " << gap_ns / 1000 << " us";
  }
  EXPECT_EQ(timeouts, 0U);
  EXPECT_EQ(missed, 0U);
}

// The timeout still counts from the first command: a motor that died in the start-up gap
// faults one reply timeout after the first write().
TEST(CanStartUp, AMotorSilentFromTheFirstCommandStillTimesOut) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("silent:j2:0.0").value());
  rig.clock.advance(50'000'000);
  int ticks = 0;
  while (!rig.hal->counters().fault_latched.load() && ticks < 100) {
    rig.tick();
    ++ticks;
  }
  // 20 ms reply timeout at 2 ms per tick: the 11th read() after the first write() sees 22 ms.
  EXPECT_EQ(ticks, 12);
  EXPECT_EQ(static_cast<CanFaultCause>(rig.hal->counters().motors[1].fault_cause.load()),
            CanFaultCause::kReplyTimeout);
}

}  // namespace
}  // namespace drift::hal
