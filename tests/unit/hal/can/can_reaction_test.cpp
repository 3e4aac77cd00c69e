// The CAN HAL's fault reactions, start-up refusals, temperature / stuck-encoder checks and the
// recovery behind `driftctl reset`, through real frames on the mock bus: the simulated motors and
// drives (hal/can/sim_motors.hpp) inject the fault the way hardware would (EMCY + drive fault,
// silence, a frozen encoder, a hot winding, a drive booting in Fault) and the assertions read
// what reached the simulated hardware (drive state, true velocity, applied gains).
#include <gtest/gtest.h>

#include <cmath>

#include "can_harness.hpp"

namespace drift::hal {
namespace {

namespace cia = comms::can::cia402;
using test::CanRig;
using test::mitYaml;

std::string ciaYaml(const std::string& fault_state = "damp", const std::string& extra = "") {
  std::string y = test::readFile(test::sourcePath("config/can-cia402.yaml"));
  test::replaceAll(y, "/tmp/drift-can-cia402-bus0.sock", test::canTmp("cia.sock"));
  test::replaceAll(y, "    fault_state: damp", extra + "    fault_state: " + fault_state);
  return y;
}

// Moves joint y at 1.5 rad/s for 0.2 s so that a quick stop has something to brake.
void moveY(CanRig& rig, uint32_t y) {
  for (int k = 0; k < 100; ++k) {
    rig.cmd.position[y] += 1.5 * 0.002;
    rig.tick();
  }
}

struct QuickStopTrace {
  int quick_stop_ticks = 0;       // ticks with drive y in quick stop active
  int disabled_while_moving = 0;  // ticks with y's power stage off while |v| > 0.05 rad/s
  double v_at_fault = 0.0;
  cia::DriveState end = cia::DriveState::kNotReadyToSwitchOn;
};

QuickStopTrace faultXWhileYMoves(CanRig& rig) {
  const uint32_t x = rig.jointIndex("x"), y = rig.jointIndex("y");
  rig.cmd.position[x] = rig.state.position[x];
  moveY(rig, y);
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  QuickStopTrace t;
  t.v_at_fault = rig.bankOf(y).truth(y).velocity;
  rig.bankOf(x).addFault(parseSimFault("motor_error:x:0:0:8976").value());  // 0x2310
  for (int k = 0; k < 400; ++k) {
    rig.tick();
    const auto s = rig.bankOf(y).driveState(y);
    const double v = std::abs(rig.bankOf(y).truth(y).velocity);
    if (s == cia::DriveState::kQuickStopActive) ++t.quick_stop_ticks;
    if ((s == cia::DriveState::kSwitchOnDisabled || s == cia::DriveState::kReadyToSwitchOn) &&
        v > 0.05)
      ++t.disabled_while_moving;
  }
  t.end = rig.bankOf(y).driveState(y);
  return t;
}

TEST(CanReaction, Cia402QuickStopIsHeldUntilStandstillThenDisabled) {
  CanRig rig(ciaYaml("damp"), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.tick();
  for (uint32_t j = 0; j < 3; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  const QuickStopTrace t = faultXWhileYMoves(rig);
  EXPECT_GT(t.v_at_fault, 1.0);
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  // Braking from 1.5 rad/s takes tens of ticks (time constant ~12 ms, to 0.02 rad/s): the quick
  // stop must span them, and the power stage stays on until the drive stands still.
  EXPECT_GE(t.quick_stop_ticks, 10);
  EXPECT_EQ(t.disabled_while_moving, 0);
  EXPECT_EQ(t.end, cia::DriveState::kSwitchOnDisabled);  // damp: then disable voltage
  EXPECT_EQ(rig.hal->counters().motors[rig.jointIndex("y")].quick_stops.load(), 1U);
  EXPECT_EQ(rig.hal->counters().motors[rig.jointIndex("y")].quick_stop_timeouts.load(), 0U);
  EXPECT_EQ(rig.countLines({"motor 'y' (bus0 node 2, cia402): quick stop reached standstill after",
                            "then disable voltage (fault_state damp)"}),
            1U);
  EXPECT_EQ(rig.countLines({"FAULT motor 'x'", "emergency message: code 0x2310"}), 1U);
}

TEST(CanReaction, Cia402QuickStopThenHoldReEnablesAtTheMeasuredPosition) {
  CanRig rig(ciaYaml("quick_stop_then_hold"), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.tick();
  for (uint32_t j = 0; j < 3; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  const uint32_t y = rig.jointIndex("y");
  const QuickStopTrace t = faultXWhileYMoves(rig);
  EXPECT_GE(t.quick_stop_ticks, 10);
  EXPECT_EQ(t.disabled_while_moving, 0);
  EXPECT_EQ(t.end, cia::DriveState::kOperationEnabled);  // transition 16, holding
  // Held where it stopped: the executor's command (0.3 rad further on) is ignored in fault.
  const double stopped = rig.bankOf(y).truth(y).position;
  for (int k = 0; k < 200; ++k)
    rig.tick();
  EXPECT_NEAR(rig.bankOf(y).truth(y).position, stopped, 1e-3);
  EXPECT_EQ(rig.bankOf(y).driveState(y), cia::DriveState::kOperationEnabled);
  EXPECT_EQ(rig.countLines({"motor 'y'", "quick stop reached standstill",
                            "then holding the measured position (fault_state "
                            "quick_stop_then_hold)"}),
            1U);
}

TEST(CanReaction, Cia402QuickStopTimeoutEndsIt) {
  // A drive that never reports standstill (it keeps braking past the timeout) is disabled after
  // quick_stop.timeout_ms, not before.
  CanRig rig(ciaYaml("damp", "    quick_stop: {standstill_velocity: 0.000001, timeout_ms: 30}\n"),
             "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  EXPECT_DOUBLE_EQ(rig.can.quick_stop.timeout_s, 0.03);
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.tick();
  for (uint32_t j = 0; j < 3; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  const uint32_t y = rig.jointIndex("y");
  const QuickStopTrace t = faultXWhileYMoves(rig);
  // 30 ms = 15 ticks of quick stop at least; the sim's "target reached" needs |v| < 0.01.
  EXPECT_GE(t.quick_stop_ticks, 14);
  EXPECT_EQ(t.end, cia::DriveState::kSwitchOnDisabled);
  const uint64_t timeouts = rig.hal->counters().motors[y].quick_stop_timeouts.load();
  EXPECT_LE(timeouts, 1U);
}

TEST(CanReaction, MitHoldKeepsTheHealthyMotorsStiffAtTheirMeasuredPosition) {
  std::string y = mitYaml();
  test::replaceAll(y, "    fault_state: damp", "    fault_state: hold");
  CanRig rig(y);
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 20; ++k) {
    for (uint32_t j = 0; j < rig.cmd.joints; ++j)
      rig.cmd.position[j] = rig.state.position[j];
    rig.tick();
  }
  rig.bankOf(2).addFault(parseSimFault("silent:j3:0").value());
  for (int k = 0; k < 40; ++k)
    rig.tick();
  ASSERT_TRUE(rig.hal->counters().fault_latched.load());
  rig.cmd.position[0] += 1.0;  // ignored: in fault the HAL holds
  for (int k = 0; k < 10; ++k)
    rig.tick();
  const double held = rig.state.position[0];
  // Pushed 0.1 rad away, j1 springs back: it is held stiff (its joint kp), not damped.
  rig.bankOf(0).setPosition(0, held + 0.1);
  for (int k = 0; k < 200; ++k)
    rig.tick();
  EXPECT_NEAR(rig.bankOf(0).truth(0).position, held, 0.01);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j3'", "reply timeout", "safe state: hold"}), 1U);
}

TEST(CanStartUp, Cia402DrivePoweringUpInFaultIsRefusedNamingNodeAnd603F) {
  CanRig rig(ciaYaml(), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  EXPECT_FALSE(rig.can.fault_reset_on_start);
  rig.banks[0]->addFault(parseSimFault("powerup_fault:y:0:0:12816").value());  // 0x3210
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("refusing activation: motor 'y' (bus0 node 2, cia402) powered up in "
                           "fault: error code 0x3210 (0x603F: "),
            std::string::npos)
      << r.error();
  EXPECT_NE(r.error().find("hal.can.fault_reset_on_start: true"), std::string::npos);
  rig.pump();
  // Never reset: the drive is still in Fault.
  EXPECT_EQ(rig.banks[0]->driveState(1), cia::DriveState::kFault);
}

TEST(CanStartUp, FaultResetOnStartResetsTheDriveAndLogsIt) {
  CanRig rig(ciaYaml("damp", "    fault_reset_on_start: true\n"), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  EXPECT_TRUE(rig.can.fault_reset_on_start);
  rig.banks[0]->addFault(parseSimFault("powerup_fault:y:0:0:12816").value());
  ASSERT_TRUE(rig.start()) << rig.error;
  EXPECT_EQ(rig.countLines({"can: motor 'y' (bus0 node 2, cia402) powered up in fault: error code "
                            "0x3210",
                            "resetting it (hal.can.fault_reset_on_start: true)"}),
            1U);
  rig.pump();
  EXPECT_EQ(rig.banks[0]->driveState(1), cia::DriveState::kOperationEnabled);
}

TEST(CanStartUp, DamiaoMotorStayingDisabledAfterEnterIsRefused) {
  std::string y = mitYaml("", "dm8009");
  test::replaceAll(y, "bringup_timeout_ms: 2000", "bringup_timeout_ms: 100");
  CanRig rig(y);
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  rig.bankOf(6).addFault(parseSimFault("stays_disabled:j7:0").value());
  ASSERT_TRUE(rig.hal->configure());
  auto r = rig.hal->activate();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("motor 'j7' (bus1 id 7, mit dm8009) answered 'enter motor mode' with "
                           "status 'disabled' (Damiao status 0x0)"),
            std::string::npos)
      << r.error();
}

TEST(CanTemperature, WarnOnceThenFaultAtTheModelThreshold) {
  CanRig rig(mitYaml("", "dm8009"));
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  const uint32_t j7 = rig.jointIndex("j7");
  EXPECT_DOUBLE_EQ(rig.can.motors[j7].range.temp_warn_c, 80.0);
  EXPECT_DOUBLE_EQ(rig.can.motors[j7].range.temp_fault_c, 100.0);
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 10; ++k)
    rig.tick();
  rig.bankOf(j7).addFault(parseSimFault("temperature:j7:0:0.1:85").value());
  for (int k = 0; k < 30; ++k)
    rig.tick();
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  EXPECT_EQ(rig.hal->counters().motors[j7].temp_warnings.load(), 1U);
  EXPECT_EQ(rig.countLines({"WARNING motor 'j7'", "temperature 85 degC reached temp_warn_c 80"}),
            1U);
  // 120 degC with no error code in the reply: a fault all the same.
  rig.bankOf(j7).addFault(parseSimFault("temperature:j7:0:0:120").value());
  for (int k = 0; k < 100 && !rig.hal->counters().fault_latched.load(); ++k)
    rig.tick();
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  EXPECT_LT(rig.hal->counters().motors[j7].error_code.load(), 0x8);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j7'",
                            "over-temperature: reported 120 degC (fault at "
                            "100.0 degC, model dm8009)"}),
            1U);
}

TEST(CanStuckEncoder, FrozenRepliesWhileTheCommandMovesLatch) {
  CanRig rig(mitYaml("    stuck_encoder: {motion: 0.1, time_ms: 50}\n"));
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.tick();
  for (uint32_t j = 0; j < rig.cmd.joints; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  // Moving 0.4 rad in 0.4 s with a healthy encoder: no fault.
  for (int k = 0; k < 200; ++k) {
    rig.cmd.position[2] += 0.002;
    rig.tick();
  }
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  rig.bankOf(2).addFault(parseSimFault("frozen_position:j3:0").value());
  int ticks = 0;
  while (!rig.hal->counters().fault_latched.load() && ticks < 500) {
    rig.cmd.position[2] -= 0.002;
    rig.tick();
    ++ticks;
  }
  ASSERT_TRUE(rig.hal->counters().fault_latched.load());
  // 0.1 rad of commanded motion at 1 rad/s takes 50 ticks; the time bound is 25 ticks.
  EXPECT_GE(ticks, 50);
  EXPECT_LE(ticks, 60);
  EXPECT_EQ(rig.countLines({"FAULT motor 'j3'", "stuck encoder: position replies unchanged for"}),
            1U);
}

// Runs ticks until the HAL's recovery ends (or 2 s of ticks).
RecoveryStatus runRecovery(CanRig& rig, std::string* reason) {
  EXPECT_TRUE(rig.hal->requestRecovery());
  RecoveryStatus st = RecoveryStatus::kRunning;
  for (int k = 0; k < 1000 && st == RecoveryStatus::kRunning; ++k) {
    rig.tick();
    st = rig.hal->recoveryStatus(reason);
  }
  return st;
}

TEST(CanRecovery, ResetReRunsTheBringUpOnceTheMotorRepliesAgain) {
  CanRig rig(mitYaml());
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (int k = 0; k < 20; ++k) {
    for (uint32_t j = 0; j < rig.cmd.joints; ++j)
      rig.cmd.position[j] = rig.state.position[j];
    rig.tick();
  }
  // Silent (and limp) for 0.2 s from now.
  rig.bankOf(0).setEpoch(rig.clock.nowNs());
  rig.bankOf(0).addFault(parseSimFault("silent:j1:0:0.2").value());
  for (int k = 0; k < 30; ++k)
    rig.tick();
  ASSERT_TRUE(rig.hal->counters().fault_latched.load());
  std::string reason;
  // Still silent: refused, naming the motor and the cause.
  ASSERT_EQ(runRecovery(rig, &reason), RecoveryStatus::kRefused);
  EXPECT_NE(reason.find("motor 'j1' (bus0 id 1, mit ak80-9) did not recover: reply timeout"),
            std::string::npos)
      << reason;
  rig.hal->clearFaultFromRT();
  EXPECT_TRUE(rig.hal->counters().fault_latched.load());
  // The motor sags while limp; once it answers again, the reset re-enters motor mode.
  rig.bankOf(0).setPosition(0, rig.bankOf(0).truth(0).position + 0.3);
  for (int k = 0; k < 100; ++k)
    rig.tick();
  ASSERT_EQ(runRecovery(rig, &reason), RecoveryStatus::kDone) << reason;
  rig.tick();
  const double measured = rig.state.position[0];
  EXPECT_NEAR(measured, rig.bankOf(0).truth(0).position, 1e-3);
  rig.hal->clearFaultFromRT();  // the executor's reset
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  // An executor that still holds the pre-fault pose 0.3 rad away: never a step beyond the bound.
  rig.cmd.position[0] = measured - 0.3 - 0.5;
  rig.tick();
  rig.tick();
  EXPECT_GT(rig.hal->counters().motors[0].step_clamped.load(), 0U);
  EXPECT_TRUE(rig.bankOf(0).enabled(0));
  EXPECT_EQ(rig.countLines({"motor 'j1'", "recovered from reply timeout"}), 1U);
  EXPECT_EQ(rig.countLines({"motor 'j1'", "reset refused: reply timeout"}), 1U);
  EXPECT_EQ(rig.hal->counters().recoveries.load(), 1U);
  EXPECT_EQ(rig.hal->counters().recovery_refused.load(), 1U);
}

}  // namespace
}  // namespace drift::hal

namespace drift::hal {
namespace {

TEST(CanRecovery, Cia402ResetRunsTheStateMachineAgainAndHoldsTheMeasuredPosition) {
  CanRig rig(ciaYaml("damp"), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  rig.tick();
  for (uint32_t j = 0; j < 3; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  const uint32_t x = rig.jointIndex("x");
  // x faults for 0.1 s (EMCY 0x2310, drive in Fault); the HAL never resets it by itself.
  rig.bankOf(x).setEpoch(rig.clock.nowNs());
  rig.bankOf(x).addFault(parseSimFault("motor_error:x:0:0.1:8976").value());
  for (int k = 0; k < 150; ++k)
    rig.tick();
  ASSERT_TRUE(rig.hal->counters().fault_latched.load());
  EXPECT_EQ(rig.bankOf(x).driveState(x), cia::DriveState::kFault);
  std::string reason;
  ASSERT_EQ(runRecovery(rig, &reason), RecoveryStatus::kDone) << reason;
  EXPECT_EQ(rig.bankOf(x).driveState(x), cia::DriveState::kOperationEnabled);
  const double measured = rig.state.position[x];
  rig.hal->clearFaultFromRT();
  EXPECT_FALSE(rig.hal->counters().fault_latched.load());
  // The executor's reset holds the measured positions; the healthy drives, disabled by the
  // damp reaction, are enabled again by the normal state machine.
  for (uint32_t j = 0; j < 3; ++j)
    rig.cmd.position[j] = rig.state.position[j];
  for (int k = 0; k < 50; ++k)
    rig.tick();
  EXPECT_EQ(rig.last_read, HalStatus::kOk);
  for (uint32_t j = 0; j < 3; ++j)
    EXPECT_EQ(rig.bankOf(j).driveState(j), cia::DriveState::kOperationEnabled) << j;
  EXPECT_NEAR(rig.bankOf(x).truth(x).position, measured, 1e-3);
  EXPECT_EQ(rig.countLines({"motor 'x' (bus0 node 1, cia402): reset: re-running its bring-up"}),
            1U);
  EXPECT_EQ(rig.countLines({"motor 'x'", "recovered from emergency message"}), 1U);
}

}  // namespace
}  // namespace drift::hal
