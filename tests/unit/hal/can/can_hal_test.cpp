// CanHal against simulated MIT motors on in-process mock buses, tick by tick with a manual clock:
// bring-up, tracking, the joint<->motor mapping, every injected fault ending in the safe state
// with its counter and a log line naming the motor and the cause, and the frame-log checks.
#include "hal/can/can_hal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "can_harness.hpp"
#include "tests/support/alloc_guard.hpp"

namespace drift::hal {
namespace {

using test::CanRig;
using test::mitYaml;
namespace cc = comms::can;
namespace mit = comms::can::mit;

constexpr double kPi = 3.14159265358979323846;

// A smooth reference for joint i at time t (s): amplitudes well inside the limits.
double ref(uint32_t i, double t) {
  return 0.3 * std::sin(2.0 * kPi * 0.5 * t + 0.7 * i);
}
double dref(uint32_t i, double t) {
  return 0.3 * 2.0 * kPi * 0.5 * std::cos(2.0 * kPi * 0.5 * t + 0.7 * i);
}

void setReference(CanRig& rig, double t) {
  for (uint32_t i = 0; i < rig.cmd.joints; ++i) {
    rig.cmd.position[i] = ref(i, t);
    rig.cmd.velocity[i] = dref(i, t);
  }
}

// Runs `ticks` ticks tracking the reference; returns the max |q - ref| after `settle` ticks.
double track(CanRig& rig, int ticks, int settle, int start_tick = 0) {
  double worst = 0.0;
  const double dt = 1.0 / rig.cfg.rates.motorHz();
  for (int k = start_tick; k < start_tick + ticks; ++k) {
    setReference(rig, k * dt);
    rig.tick();
    if (k - start_tick >= settle && rig.last_read != HalStatus::kFault) {
      for (uint32_t i = 0; i < rig.cmd.joints; ++i) {
        // state was read at the start of tick k: compare with the reference one tick earlier.
        worst = std::max(worst, std::abs(rig.state.position[i] - ref(i, (k - 1) * dt)));
      }
    }
  }
  return worst;
}

TEST(CanHal, BringsUpSevenMotorsOnTwoBusesAndTracks) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  EXPECT_EQ(rig.countLines({"7 motors up on 2 buses"}), 1U);
  for (uint32_t i = 0; i < 7; ++i)
    EXPECT_TRUE(rig.bankOf(i).enabled(i)) << i;
  const double worst = track(rig, 1500, 250);  // 3 s at 500 Hz, judged after 0.5 s
  EXPECT_LT(worst, 0.02);
  const auto& c = rig.hal->counters();
  EXPECT_EQ(c.ticks.load(), 1500U);
  EXPECT_FALSE(c.fault_latched.load()) << ::testing::PrintToString(rig.logLines());
  EXPECT_EQ(c.faults.load(), 0U);
  for (uint32_t i = 0; i < 7; ++i) {
    EXPECT_EQ(c.motors[i].commands.load(), 1500U) << i;
    EXPECT_EQ(c.motors[i].missed_replies.load(), 0U) << i;
    EXPECT_EQ(c.motors[i].timeouts.load(), 0U) << i;
    EXPECT_EQ(c.motors[i].saturated.load(), 0U) << i;
    EXPECT_GE(c.motors[i].replies.load(), 1500U) << i;  // + the bring-up replies
  }
  // The replies of the last tick were sent at the current simulation time: the HAL's view equals
  // the simulated joint within one position count of the codec (direction -1 on j2/j6 and the
  // zero offset of j4 undone correctly).
  ASSERT_EQ(rig.hal->read(rig.state), HalStatus::kOk);
  for (uint32_t i = 0; i < 7; ++i) {
    EXPECT_NEAR(rig.state.position[i], rig.bankOf(i).truth(i).position, 25.0 / 65535.0) << i;
  }
  EXPECT_EQ(c.buses[0].rx_unknown.load(), 0U);
  EXPECT_EQ(c.buses[1].rx_malformed.load(), 0U);
  EXPECT_EQ(c.buses[0].tx_dropped.load(), 0U);
  ASSERT_TRUE(rig.hal->deactivate());
  rig.pump();  // deliver the final "exit motor mode" frames
  for (uint32_t i = 0; i < 7; ++i)
    EXPECT_FALSE(rig.bankOf(i).enabled(i)) << "exit motor mode " << i;
}

TEST(CanHal, MotorSideFramesFollowTheMapping) {
  const std::string log_path = test::canTmp("mapping.log");
  CanRig rig(mitYaml("    frame_log: " + log_path + "\n"));
  ASSERT_TRUE(rig.start()) << rig.error;
  // j2 (id 2) has direction -1, j4 (id 4) zero_offset 0.1: the motors must see -q and q + 0.1.
  rig.cmd.position.fill(0.0);
  rig.cmd.position[1] = 0.2;
  rig.cmd.position[3] = 0.2;
  rig.cmd.effort[1] = 1.0;
  for (int k = 0; k < 400; ++k)
    rig.tick();
  // +1 Nm feed-forward on j2 against kp 60 settles 1/60 rad beyond the target: the torque sign
  // follows the direction like the position does.
  EXPECT_NEAR(rig.bankOf(1).truth(1).position, 0.2 + 1.0 / 60.0, 0.002);
  EXPECT_NEAR(rig.bankOf(3).truth(3).position, 0.2, 0.002);
  EXPECT_NEAR(rig.state.position[1], 0.2 + 1.0 / 60.0, 0.002);
  EXPECT_NEAR(rig.state.position[3], 0.2, 0.002);
  rig.hal.reset();  // closes and flushes the frame log
  std::ifstream in(log_path);
  std::string line;
  size_t n2 = 0, n4 = 0;
  while (std::getline(in, line)) {
    const auto lf = cc::parseCandump(line);
    ASSERT_TRUE(lf) << line;
    const auto cmd = mit::unpackCommand(lf->frame, mit::Range{});
    if (!cmd || cmd->kp == 0.0) continue;  // replies, specials, bring-up keep-alives, shutdown
    if (lf->frame.rawId() == 2) {
      ++n2;
      EXPECT_NEAR(cmd->p, -0.2, 25.0 / 65535);  // direction -1
      EXPECT_NEAR(cmd->t, -1.0, 36.0 / 4095);
      EXPECT_NEAR(cmd->kp, 60.0, 500.0 / 4095);
    } else if (lf->frame.rawId() == 4) {
      ++n4;
      EXPECT_NEAR(cmd->p, 0.3, 25.0 / 65535);  // zero_offset 0.1
    }
  }
  EXPECT_EQ(n2, 400U);
  EXPECT_EQ(n4, 400U);
  ::unlink(log_path.c_str());
}

struct FaultCase {
  const char* name;
  std::string spec;  // SimFault spec; target a joint or a bus
  std::string can_extra;
  std::string j7_model;
  CanFaultCause cause;
  std::vector<uint32_t> faulted;  // joints that must fault
  std::vector<std::string> log;   // substrings of the log line
};

// Names the parameter in test listings instead of dumping its bytes.
void PrintTo(const FaultCase& fc, std::ostream* os) {
  *os << fc.name;
}

class CanHalFaults : public ::testing::TestWithParam<FaultCase> {};

TEST_P(CanHalFaults, EndsInTheSafeStateWithCounterAndLogLine) {
  const FaultCase& fc = GetParam();
  const std::string log_path = test::canTmp("frames.log");
  CanRig rig(mitYaml(fc.can_extra + "    frame_log: " + log_path + "\n", fc.j7_model));
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  auto f = parseSimFault(fc.spec);
  ASSERT_TRUE(f) << f.error();
  for (auto& b : rig.banks)
    b->addFault(f.value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 100, 1000);  // 0.2 s healthy; the faults start at 0.2 s
  ASSERT_FALSE(rig.hal->counters().fault_latched.load()) << "fault before injection";
  const int64_t inject_ns = rig.clock.nowNs();
  track(rig, 200, 1000, 100);  // 0.4 s with the fault
  const auto& c = rig.hal->counters();
  EXPECT_TRUE(c.fault_latched.load());
  EXPECT_EQ(rig.last_read, HalStatus::kFault);
  for (uint32_t j : fc.faulted) {
    EXPECT_EQ(c.motors[j].faults.load(), 1U) << "joint " << j;
    EXPECT_EQ(static_cast<CanFaultCause>(c.motors[j].fault_cause.load()), fc.cause)
        << "joint " << j;
    std::vector<std::string> parts = fc.log;
    parts.push_back("motor '" + rig.cfg.robot.joints[j].name + "'");
    parts.push_back(toString(fc.cause));
    parts.push_back("safe state: damp");
    EXPECT_EQ(rig.countLines(parts), 1U) << "joint " << j;
  }
  EXPECT_EQ(c.faults.load(), fc.faulted.size());
  ASSERT_TRUE(rig.hal->deactivate());

  // The frame log: every MIT command the HAL sent decodes to finite values inside the joint
  // limits; from the first fault on, every command is the damp safe state (kp 0, kd damp_kd).
  std::ifstream in(log_path);
  std::string line;
  size_t commands = 0, damp = 0;
  int64_t first_fault_ns = std::numeric_limits<int64_t>::max();
  std::vector<std::string> all;
  while (std::getline(in, line))
    all.push_back(line);
  (void)inject_ns;
  // Pass 1: the time of the fault = first tick at which every healthy-motor command is damp.
  for (const auto& l : all) {
    const auto lf = cc::parseCandump(l);
    ASSERT_TRUE(lf) << l;
    const cc::Frame& fr = lf->frame;
    if (fr.isError() || fr.rawId() < 1 || fr.rawId() > 7 || fr.len != 8 || mit::asSpecial(fr))
      continue;
    const auto& m = rig.can.motors[fr.rawId() - 1];
    const auto& j = rig.cfg.robot.joints[m.joint_index];
    const auto d = mit::unpackCommand(fr, m.range);
    ASSERT_TRUE(d);
    ++commands;
    const double q = m.direction * (d->p - m.zero_offset) / m.gear_ratio;
    const double qstep = 25.0 / 65535.0;
    EXPECT_GE(q, j.position_min - qstep) << l;
    EXPECT_LE(q, j.position_max + qstep) << l;
    EXPECT_LE(std::abs(d->v), j.velocity_max * m.gear_ratio + 100.0 / 4095) << l;
    EXPECT_LE(std::abs(d->t), j.effort_max / m.gear_ratio + 36.0 / 4095) << l;
    EXPECT_TRUE(std::isfinite(d->p) && std::isfinite(d->kp) && std::isfinite(d->kd));
    if (d->kp == 0.0 && std::abs(d->kd - rig.can.damp_kd) <= 5.0 / 4095) {
      ++damp;
      first_fault_ns = std::min(first_fault_ns, lf->stamp_ns);
    } else if (lf->stamp_ns > first_fault_ns) {
      ADD_FAILURE() << "non-safe command after the fault: " << l;
    }
  }
  EXPECT_GT(commands, 7U * 250U);
  EXPECT_GT(damp, 0U);
  EXPECT_GE(first_fault_ns, inject_ns / 1000 * 1000);
  ::unlink(log_path.c_str());
}

// The Damiao-format variant of the j7 motor used by the motor_error case.
const std::string kDamiaoModel =
    "    models:\n      ak70-10-dm: {p_max: 12.5, v_max: 50.0, t_max: 25.0, kp_max: 500.0, "
    "kd_max: 5.0, reply: damiao8}\n";

INSTANTIATE_TEST_SUITE_P(Injected, CanHalFaults,
                         ::testing::Values(FaultCase{"lost_replies",
                                                     "lost_replies:j3:0.2:0.2",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kReplyTimeout,
                                                     {2},
                                                     {"no reply for", "limit 20.0 ms"}},
                                           FaultCase{"late_replies",
                                                     "late_replies:j5:0.2:0:40",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kReplyTimeout,
                                                     {4},
                                                     {"bus1 id 5"}},
                                           FaultCase{"silent",
                                                     "silent:j1:0.2",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kReplyTimeout,
                                                     {0},
                                                     {"bus0 id 1, mit ak80-9"}},
                                           FaultCase{"wrong_id",
                                                     "wrong_id:j2:0.2",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kReplyTimeout,
                                                     {1},
                                                     {"no reply for"}},
                                           FaultCase{"malformed",
                                                     "malformed:j6:0.2:0.05",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kMalformedReply,
                                                     {5},
                                                     {"payload of 3 bytes"}},
                                           FaultCase{"motor_error",
                                                     "motor_error:j7:0.2:0:10",
                                                     kDamiaoModel,
                                                     "ak70-10-dm",
                                                     CanFaultCause::kMotorError,
                                                     {6},
                                                     {"code 0xa (overcurrent)"}},
                                           FaultCase{"error_passive",
                                                     "error_passive:bus1:0.2",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kErrorPassive,
                                                     {4, 5, 6},
                                                     {"on bus bus1"}},
                                           FaultCase{"bad_position",
                                                     "bad_position:j3:0.2:0:12.5",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kFeedbackPosition,
                                                     {2},
                                                     {"reported position +12.500 rad"}},
                                           // |ref| <= 0.3: a step to -2.6 (inside the 0.2 rad
                                           // margin of [-2.5, 2.5]) is > 50 rad/s * 2 ms + 0.2.
                                           FaultCase{"position_jump",
                                                     "bad_position:j3:0.2:0:-2.6",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kFeedbackJump,
                                                     {2},
                                                     {"position jumped by -"}},
                                           FaultCase{"bus_off",
                                                     "bus_off:bus0:0.2:0.1",
                                                     "",
                                                     "ak70-10",
                                                     CanFaultCause::kBusOff,
                                                     {0, 1, 2, 3},
                                                     {"on bus bus0"}}),
                         [](const auto& tp) { return std::string(tp.param.name); });

TEST(CanHal, LateRepliesBelowTheTimeoutAreCountedNotFaulted) {
  CanRig rig(mitYaml());
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("late_replies:j5:0.0:0.2:5").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 400, 1000);
  const auto& c = rig.hal->counters();
  EXPECT_FALSE(c.fault_latched.load());
  // A 5 ms delay shifts j5's replies by 2.5 periods: the first three ticks of the window end
  // without a reply, then one (late) reply arrives per tick again; none is lost.
  EXPECT_EQ(c.motors[4].missed_replies.load(), 3U);
  EXPECT_EQ(c.motors[4].replies.load(), c.motors[0].replies.load());
  EXPECT_EQ(c.motors[4].timeouts.load(), 0U);
  EXPECT_EQ(c.motors[0].missed_replies.load(), 0U);
}

TEST(CanHal, WrongIdRepliesAreCountedAsUnknown) {
  CanRig rig(mitYaml());
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("wrong_id:j2:0.0:0.004").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 100, 1000);
  const auto& c = rig.hal->counters();
  EXPECT_FALSE(c.fault_latched.load());  // 2 ticks of wrong ids < 20 ms timeout
  EXPECT_EQ(c.buses[0].rx_unknown.load(), 2U);
  EXPECT_EQ(c.motors[1].missed_replies.load(), 2U);
  // The payload names motor 0x7f (the simulated wrong id); the CAN id is the reply id 0.
  EXPECT_EQ(rig.countLines({"bus bus0: MIT reply on id 0x0 names motor 0x7f, which no configured "
                            "motor on that reply id has (wrong motor id?), 1 so far"}),
            1U);
  EXPECT_EQ(rig.countLines({"unknown id 0x0"}), 0U);
}

TEST(CanHal, AVanishedBrokerIsLoggedOnceAndTheMotorsTimeOut) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 10; ++k)
    rig.tick();
  rig.banks.erase(rig.banks.begin() + 1);  // bus1's motors, then its broker, go away
  rig.buses.erase(rig.buses.begin() + 1);
  for (int k = 0; k < 100; ++k)
    rig.tick();
  const auto& c = rig.hal->counters();
  EXPECT_GT(c.buses[1].rx_errors.load() + c.buses[1].tx_errors.load(), 50U);
  EXPECT_EQ(rig.countLines({"bus bus1 (mock:", "failed: "}),
            c.buses[1].tx_errors.load() > 0 && c.buses[1].rx_errors.load() > 0 ? 2U : 1U);
  EXPECT_EQ(rig.countLines({"bus bus0 (mock:", "failed: "}), 0U);
  EXPECT_TRUE(c.fault_latched.load());
  EXPECT_EQ(static_cast<CanFaultCause>(c.motors[4].fault_cause.load()),
            CanFaultCause::kReplyTimeout);
}

TEST(CanHal, MalformedRepliesAreLoggedAtPowersOfTwo) {
  CanRig rig(mitYaml());
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("malformed:j6:0.0").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 200; ++k)
    rig.tick();
  const auto& c = rig.hal->counters();
  const uint64_t n = c.motors[5].malformed.load();
  EXPECT_GE(n, 199U);  // one per tick; the last tick's reply is still in flight
  // 1, 2, 4, ..., 128: 8 lines for 199 or 200 frames, one FAULT line.
  EXPECT_EQ(rig.countLines({"bus bus1: malformed frame id 0x0 length 3 from motor 'j6'"}), 8U);
  EXPECT_EQ(rig.countLines({"length 3 from motor 'j6'", ", 128 so far (logged at 1, 2, 4, 8"}), 1U);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j6'", "malformed reply"}), 1U);
}

TEST(CanHal, ErrorWarningIsReportedNotFaulted) {
  CanRig rig(mitYaml());
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("error_warning:bus1:0.0").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 50, 1000);
  const auto& c = rig.hal->counters();
  EXPECT_FALSE(c.fault_latched.load());
  EXPECT_EQ(c.buses[1].warnings.load(), 1U);
  EXPECT_EQ(c.buses[1].error_frames.load(), 1U);
  EXPECT_EQ(static_cast<cc::BusState>(c.buses[1].state.load()), cc::BusState::kWarning);
  EXPECT_EQ(rig.countLines({"bus bus1", "is now warning (tx errors 100"}), 1U);
}

TEST(CanHal, BusOffWithRestartRecoveryReenablesTheMotors) {
  std::string y = mitYaml();
  test::replaceAll(y, "bus_off_recovery: latch", "bus_off_recovery: restart");
  CanRig rig(y);
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("bus_off:bus0:0.0:0.05").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 10, 1000);
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  EXPECT_EQ(rig.last_read, HalStatus::kFault);
  track(rig, 200, 1000, 10);
  const auto& c = rig.hal->counters();
  EXPECT_EQ(c.buses[0].bus_off.load(), 1U);
  EXPECT_EQ(c.buses[0].restarts.load(), 1U);
  EXPECT_FALSE(c.fault_latched.load());
  EXPECT_EQ(rig.last_read, HalStatus::kOk);
  for (uint32_t j = 0; j < 4; ++j) {
    EXPECT_EQ(c.motors[j].faults.load(), 1U);
    EXPECT_EQ(c.motors[j].fault_cause.load(), 0U);
    EXPECT_TRUE(rig.bankOf(j).enabled(j));
  }
  EXPECT_EQ(rig.countLines({"bus bus0: controller restarted; re-enabling 4 motors"}), 1U);
}

TEST(CanHal, NonFiniteCommandIsNeverSent) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 20, 1000);
  rig.cmd.position[2] = std::numeric_limits<double>::quiet_NaN();
  rig.tick();
  const auto& c = rig.hal->counters();
  EXPECT_EQ(c.motors[2].nonfinite.load(), 1U);
  EXPECT_EQ(static_cast<CanFaultCause>(c.motors[2].fault_cause.load()),
            CanFaultCause::kNonFiniteCommand);
  rig.tick();
  EXPECT_EQ(rig.last_read, HalStatus::kFault);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j3'", "non-finite command"}), 1U);
}

TEST(CanHal, CommandsBeyondJointLimitsAreClampedAndCounted) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.cmd.position.fill(0.0);
  rig.cmd.position[0] = 10.0;  // limit 2.5
  rig.cmd.effort[4] = -1e9;    // limit 12 Nm
  for (int k = 0; k < 3; ++k)
    rig.tick();
  const auto& c = rig.hal->counters();
  EXPECT_EQ(c.motors[0].saturated.load(), 3U);
  EXPECT_EQ(c.motors[4].saturated.load(), 3U);
  EXPECT_EQ(c.motors[1].saturated.load(), 0U);
  EXPECT_FALSE(c.fault_latched.load());
}

TEST(CanHal, ZeroOnStartMakesTheCurrentPoseMotorZero) {
  std::string y = mitYaml();
  test::replaceAll(
      y, "{joint: j1, bus: bus0, id: 1, protocol: mit, model: ak80-9}",
      "{joint: j1, bus: bus0, id: 1, protocol: mit, model: ak80-9, zero_on_start: true, "
      "zero_offset: -0.3}");
  CanRig rig(y);
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  rig.bankOf(0).setPosition(0, 0.3);       // the arm rests at j1 = 0.3 rad at power-up
  rig.bankOf(0).setEncoderBias(0, 1.234);  // and the motor's encoder zero is somewhere else
  ASSERT_TRUE(rig.start()) << rig.error;
  EXPECT_EQ(rig.bankOf(0).stats(0).specials, 2U);  // enter motor mode, set zero
  EXPECT_EQ(rig.bankOf(1).stats(1).specials, 1U);  // enter only
  // Motor 0 is now the power-up pose; zero_offset -0.3 says that pose is joint 0.3.
  rig.cmd.position.fill(0.0);
  rig.cmd.position[0] = 0.3;
  rig.tick();
  rig.tick();
  EXPECT_NEAR(rig.state.position[0], 0.3, 25.0 / 65535);
  EXPECT_NEAR(rig.bankOf(0).truth(0).position, 0.3, 1e-3);
}

TEST(CanHal, DisableSafeStateExitsMotorModeOnEveryMotor) {
  std::string y = mitYaml();
  test::replaceAll(y, "fault_state: damp ", "fault_state: disable ");
  CanRig rig(y);
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  for (auto& b : rig.banks)
    b->addFault(parseSimFault("silent:j4:0.1").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  track(rig, 200, 1000);
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  EXPECT_EQ(rig.countLines({"FAULT motor 'j4'", "reply timeout", "safe state: disable"}), 1U);
  for (uint32_t j = 0; j < 7; ++j) {
    if (j == 3) continue;  // the silent one is limp anyway
    EXPECT_FALSE(rig.bankOf(j).enabled(j)) << j;
    EXPECT_DOUBLE_EQ(rig.bankOf(j).truth(j).effort, 0.0) << j;
  }
}

TEST(CanHal, RtPathAllocatesNothing) {
  if (!test::allocCountingAvailable()) {
    GTEST_SKIP() << "allocation counting is unavailable in this build (sanitizers)";
  }
  const std::string log_path = test::canTmp("alloc.log");
  CanRig rig(mitYaml("    frame_log: " + log_path + "\n"));
  // Faulted paths too: a malformed reply, bus-off and restart, event logging, the safe state.
  for (auto& b : rig.banks) {
    b->addFault(parseSimFault("late_replies:j1:0.05:0.05:5").value());
    b->addFault(parseSimFault("wrong_id:j2:0.08:0.004").value());
    b->addFault(parseSimFault("malformed:j6:0.1").value());
    b->addFault(parseSimFault("bus_off:bus0:0.15:0.05").value());
  }
  ASSERT_TRUE(rig.start()) << rig.error;
  uint64_t allocs = 0;
  for (int k = 0; k < 200; ++k) {
    setReference(rig, k * 0.002);
    {
      test::AllocGuard guard;
      rig.last_read = rig.hal->read(rig.state);
      rig.last_write = rig.hal->write(rig.cmd);
      allocs += guard.count();
    }
    rig.pump();
    rig.clock.advance(rig.period_ns);
  }
  EXPECT_EQ(allocs, 0U);
  const auto& c = rig.hal->counters();
  EXPECT_TRUE(c.fault_latched.load());
  EXPECT_EQ(c.buses[0].bus_off.load(), 1U);
  EXPECT_EQ(c.buses[0].restarts.load(), 1U);
  EXPECT_GT(c.buses[0].rx_unknown.load(), 0U);
  EXPECT_EQ(static_cast<CanFaultCause>(c.motors[5].fault_cause.load()),
            CanFaultCause::kMalformedReply);
  rig.hal.reset();
  ::unlink(log_path.c_str());
}

TEST(CanHal, BringUpFailsNamingTheSilentMotor) {
  CanRig rig(mitYaml());
  for (auto& b : rig.banks) {
    b->setEpoch(0);
    b->addFault(parseSimFault("silent:j6:0.0").value());
  }
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("motor 'j6' (bus1 id 6, mit ak70-10) did not answer 'enter motor mode'"),
            std::string::npos)
      << r.error();
  EXPECT_EQ(r.error().find("'j5'"), std::string::npos) << r.error();
}

TEST(CanHal, ConfigureNamesAMissingBroker) {
  const std::string y = mitYaml();  // nobody listens on these paths
  auto cfg = config::parseConfig(y, "x.yaml");
  ASSERT_TRUE(cfg) << cfg.error();
  ASSERT_TRUE(cfg->hal.can);
  CanHal hal(cfg.value(), *cfg->hal.can);
  auto r = hal.configure();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("hal.can.buses 'bus0': mock:/tmp/"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("cannot connect to the mock bus broker"), std::string::npos)
      << r.error();
}

}  // namespace
}  // namespace drift::hal
