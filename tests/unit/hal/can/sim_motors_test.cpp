// The simulated motors speak their protocols frame by frame: the MIT motor's special frames and
// command watchdog, the CiA 402 drive's NMT/SDO/PDO handling and state machine (incl. fault and
// fault reset), and the CAN HAL bringing up and faulting CiA 402 drives.
#include "hal/can/sim_motors.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "can_harness.hpp"
#include "comms/can/cia402.hpp"
#include "comms/can/mit_codec.hpp"

namespace drift::hal {
namespace {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;
using test::replaceAll;

std::string ciaYaml() {
  std::string y = test::readFile(test::sourcePath("config/can-cia402.yaml"));
  replaceAll(y, "/tmp/drift-can-cia402-bus0.sock", test::canTmp("cia.sock"));
  return y;
}

// One bus with the simulated motors of bus `bus` and a host endpoint driven by the test.
struct Bench {
  explicit Bench(const std::string& yaml, uint32_t bus_index = 0) : bus("bus", clock) {
    auto c = config::parseConfig(yaml, "/x/y.yaml");
    EXPECT_TRUE(c) << c.error();
    cfg = c.value();
    can = *cfg.hal.can;
    bank =
        std::make_unique<SimMotorBank>(cfg, can, bus_index, bus.attach("sim").value(), clock, &bus);
    host = bus.attach("host").value();
    bank->setEpoch(clock.nowNs());
  }
  // Delivers what is queued, lets the motors answer, returns what the host received.
  std::vector<cc::Frame> step(int64_t advance_ns = 0) {
    clock.advance(advance_ns);
    bus.pump(0);
    bank->service();
    bus.pump(0);
    std::vector<cc::Frame> got;
    cc::Frame f;
    while (host->receive(f) == cc::IoStatus::kOk)
      got.push_back(f);
    return got;
  }
  std::vector<cc::Frame> send(const cc::Frame& f, int64_t advance_ns = 0) {
    EXPECT_EQ(host->send(f), cc::IoStatus::kOk);
    return step(advance_ns);
  }
  static const cc::Frame* find(const std::vector<cc::Frame>& v, uint32_t id) {
    for (const auto& f : v) {
      if (f.rawId() == id) return &f;
    }
    return nullptr;
  }

  cc::ManualClock clock;
  cc::MockBus bus;
  config::Config cfg;
  CanHalConfig can;
  std::unique_ptr<SimMotorBank> bank;
  std::unique_ptr<cc::CanSocket> host;
};

TEST(SimMitMotor, SpecialFramesAndCommandWatchdog) {
  Bench b(test::mitYaml());
  const mit::Range r;  // ak80-9
  b.bank->setPosition(0, 0.5);
  auto got = b.send(mit::specialFrame(1, mit::Special::kEnter));
  const cc::Frame* rep = Bench::find(got, 0);
  ASSERT_NE(rep, nullptr);
  EXPECT_EQ(rep->len, 6);
  EXPECT_EQ(rep->data[0], 1);
  EXPECT_NEAR(mit::parseReply(*rep, r)->p, 0.5, 25.0 / 65535);
  EXPECT_TRUE(b.bank->enabled(0));
  // Set zero: the current position becomes motor position 0.
  got = b.send(mit::specialFrame(1, mit::Special::kZero));
  ASSERT_NE(Bench::find(got, 0), nullptr);
  EXPECT_NEAR(mit::parseReply(*Bench::find(got, 0), r)->p, 0.0, 25.0 / 65535);
  // A hold command every 10 ms keeps it driving.
  cc::Frame cmd;
  ASSERT_TRUE(mit::packCommand(1, mit::Command{0.0, 0.0, 20.0, 1.0, 0.0}, r, cmd));
  for (int i = 0; i < 5; ++i) {
    b.send(cmd, 10'000'000);
    EXPECT_FALSE(b.bank->limp(0));
  }
  // Silence: 20 ms is fine, more than 25 ms makes it limp (torque 0) until the next command.
  b.step(20'000'000);
  EXPECT_FALSE(b.bank->limp(0));
  b.step(6'000'000);
  EXPECT_TRUE(b.bank->limp(0));
  EXPECT_EQ(b.bank->stats(0).watchdog_trips, 1U);
  b.step(1'000'000);
  EXPECT_DOUBLE_EQ(b.bank->truth(0).effort, 0.0);
  b.send(cmd);
  EXPECT_FALSE(b.bank->limp(0));
  EXPECT_EQ(b.bank->stats(0).watchdog_trips, 1U);
  // Exit motor mode: limp, still answering.
  got = b.send(mit::specialFrame(1, mit::Special::kExit));
  EXPECT_NE(Bench::find(got, 0), nullptr);
  EXPECT_FALSE(b.bank->enabled(0));
  b.step(1'000'000);
  EXPECT_DOUBLE_EQ(b.bank->truth(0).effort, 0.0);
  EXPECT_EQ(b.bank->stats(0).specials, 3U);
}

TEST(SimMitMotor, DamiaoWatchdogReportsCommunicationLost) {
  std::string y = test::mitYaml(
      "    models:\n      dmx: {p_max: 12.5, v_max: 50.0, t_max: 25.0, kp_max: 500.0, kd_max: 5.0, "
      "reply: damiao8}\n",
      "dmx");
  Bench b(y, 1);
  mit::Range r;
  r.reply = mit::ReplyFormat::kDamiao8;
  b.send(mit::specialFrame(7, mit::Special::kEnter));
  auto got = b.send(mit::specialFrame(7, mit::Special::kEnter), 30'000'000);
  got = b.step();
  b.send(mit::specialFrame(7, mit::Special::kClearError));  // still limp: no command yet
  cc::Frame f;
  ASSERT_TRUE(mit::packCommand(7, mit::Command{}, r, f));
  b.step(30'000'000);
  ASSERT_TRUE(b.bank->limp(6));
  got = b.send(mit::specialFrame(7, mit::Special::kZero));
  const cc::Frame* rep = Bench::find(got, 7 + 0x10);  // Damiao default Master ID: id + 0x10
  ASSERT_NE(rep, nullptr);
  EXPECT_EQ(rep->len, 8);
  EXPECT_EQ(mit::parseReply(*rep, r)->error, 0xD);
  EXPECT_EQ(mit::parseReply(*rep, r)->id, 7);
}

TEST(SimCia402Drive, StateMachineFaultAndResetFrameByFrame) {
  Bench b(ciaYaml());
  auto got = b.step();
  ASSERT_NE(Bench::find(got, 0x701), nullptr);  // boot-up heartbeats of the three nodes
  EXPECT_EQ(*cia::parseHeartbeat(*Bench::find(got, 0x701), 1), cia::NmtState::kBootUp);
  ASSERT_NE(Bench::find(got, 0x703), nullptr);
  EXPECT_EQ(b.bank->nmtState(0), cia::NmtState::kPreOperational);

  got = b.send(cia::syncFrame());
  EXPECT_EQ(Bench::find(got, 0x181), nullptr) << "no PDOs before NMT start";

  got = b.send(cia::packSdoWrite(1, {cia::kModesOfOperation, 0, 3, 1}));  // profile velocity
  uint32_t abort = 0;
  ASSERT_NE(Bench::find(got, 0x581), nullptr);
  EXPECT_EQ(cia::parseSdoResponse(*Bench::find(got, 0x581), 0x6060, 0, &abort),
            std::optional<bool>(false));
  EXPECT_EQ(abort, 0x06090030U);
  got = b.send(cia::packSdoWrite(1, {cia::kModesOfOperation, 0, cia::kModeCsp, 1}));
  EXPECT_EQ(cia::parseSdoResponse(*Bench::find(got, 0x581), 0x6060, 0, nullptr),
            std::optional<bool>(true));

  b.send(cia::nmtFrame(cia::NmtCommand::kStart, 1));
  EXPECT_EQ(b.bank->nmtState(0), cia::NmtState::kOperational);
  EXPECT_EQ(b.bank->nmtState(1), cia::NmtState::kPreOperational);

  int32_t pos = 0;
  auto cycle = [&](uint16_t cw, std::optional<int32_t> target = std::nullopt) {
    b.host->send(cia::packRpdo1(1, {cw, target.value_or(pos)}));
    auto fr = b.send(cia::syncFrame(), 2'000'000);
    const cc::Frame* t1 = Bench::find(fr, 0x181);
    EXPECT_NE(t1, nullptr);
    EXPECT_EQ(Bench::find(fr, 0x182), nullptr) << "node 2 is not operational";
    if (t1 == nullptr) return cia::DriveState::kNotReadyToSwitchOn;
    pos = cia::parseTpdo1(*t1)->position;
    EXPECT_NE(Bench::find(fr, 0x281), nullptr) << "TPDO2";
    return cia::decodeStatusword(cia::parseTpdo1(*t1)->statusword);
  };
  EXPECT_EQ(cycle(cia::kCwDisableVoltage), cia::DriveState::kSwitchOnDisabled);
  EXPECT_EQ(cycle(cia::kCwSwitchOn), cia::DriveState::kSwitchOnDisabled);  // not allowed yet
  EXPECT_EQ(cycle(cia::kCwShutdown), cia::DriveState::kReadyToSwitchOn);
  EXPECT_EQ(cycle(cia::kCwSwitchOn), cia::DriveState::kSwitchedOn);
  EXPECT_EQ(cycle(cia::kCwEnableOperation), cia::DriveState::kOperationEnabled);

  // CSP: ramp the target 0.1 rad (joint) = 1 rad at the motor (gear 10) and follow it.
  const double cpr = b.can.motors[0].counts_per_rad;
  const int32_t start = pos;
  for (int k = 1; k <= 100; ++k) {
    cycle(cia::kCwEnableOperation, start + static_cast<int32_t>(std::lround(cpr * 1.0 * k / 100)));
  }
  for (int k = 0; k < 200; ++k)
    cycle(cia::kCwEnableOperation, start + static_cast<int32_t>(std::lround(cpr)));
  EXPECT_NEAR(b.bank->truth(0).position, 0.1, 0.005);

  // Injected drive fault: EMCY 0x2310, fault reaction, Fault. Enable commands are ignored.
  // A 5 ms fault window starting now (the bench's fault epoch is the clock start, 1 s).
  const double now_s = static_cast<double>(b.clock.nowNs() - 1'000'000'000LL) * 1e-9;
  b.bank->addFault(
      parseSimFault("motor_error:x:" + std::to_string(now_s) + ":0.005:" + std::to_string(0x2310))
          .value());
  got = b.step();
  ASSERT_NE(Bench::find(got, 0x081), nullptr);
  EXPECT_EQ(cia::parseEmcy(*Bench::find(got, 0x081))->code, 0x2310);
  EXPECT_EQ(b.bank->driveState(0), cia::DriveState::kFaultReactionActive);
  EXPECT_EQ(cycle(cia::kCwEnableOperation), cia::DriveState::kFault);
  EXPECT_EQ(cycle(cia::kCwEnableOperation), cia::DriveState::kFault);
  // Fault reset on the rising edge of bit 7, answered by an "error reset" EMCY.
  b.host->send(cia::packRpdo1(1, {cia::kCwFaultReset, pos}));
  got = b.send(cia::syncFrame(), 2'000'000);
  ASSERT_NE(Bench::find(got, 0x081), nullptr);
  EXPECT_EQ(cia::parseEmcy(*Bench::find(got, 0x081))->code, 0x0000);
  EXPECT_EQ(cia::decodeStatusword(cia::parseTpdo1(*Bench::find(got, 0x181))->statusword),
            cia::DriveState::kSwitchOnDisabled);
  // A second fault while bit 7 stays high: holding it is no edge, the drive stays in Fault.
  EXPECT_EQ(cycle(cia::kCwShutdown), cia::DriveState::kReadyToSwitchOn);
  EXPECT_EQ(cycle(cia::kCwEnableOperation), cia::DriveState::kOperationEnabled);
  // Following error: a target 2 rad (joint) away trips the drive (limit 1 rad).
  got = [&] {
    b.host->send(
        cia::packRpdo1(1, {cia::kCwEnableOperation, pos + static_cast<int32_t>(cpr * 20.0)}));
    return b.send(cia::syncFrame(), 2'000'000);
  }();
  ASSERT_NE(Bench::find(got, 0x081), nullptr);
  EXPECT_EQ(cia::parseEmcy(*Bench::find(got, 0x081))->code, 0x8611);
  EXPECT_EQ(cycle(cia::kCwFaultReset), cia::DriveState::kSwitchOnDisabled);  // edge from 0x000F
  b.bank->addFault(parseSimFault("motor_error:x:0:0:" + std::to_string(0x4210)).value());
  got = b.step();  // fault raised while the host still sends 0x0080
  EXPECT_EQ(cia::parseEmcy(*Bench::find(got, 0x081))->code, 0x4210);
  EXPECT_EQ(cycle(cia::kCwFaultReset), cia::DriveState::kFault);
  EXPECT_EQ(cycle(cia::kCwFaultReset), cia::DriveState::kFault);
  EXPECT_EQ(cycle(cia::kCwDisableVoltage), cia::DriveState::kFault);
  EXPECT_EQ(cycle(cia::kCwFaultReset), cia::DriveState::kSwitchOnDisabled);

  // Heartbeats every 100 ms carry the NMT state.
  got = b.step(100'000'000);
  ASSERT_NE(Bench::find(got, 0x701), nullptr);
  EXPECT_EQ(*cia::parseHeartbeat(*Bench::find(got, 0x701), 1), cia::NmtState::kOperational);
  EXPECT_EQ(*cia::parseHeartbeat(*Bench::find(got, 0x702), 2), cia::NmtState::kPreOperational);
}

TEST(CanHalCia402, BringsUpDrivesTracksAndFaultsToQuickStop) {
  test::CanRig rig(ciaYaml(), "can-cia402.yaml");
  ASSERT_TRUE(rig.error.empty()) << rig.error;
  ASSERT_TRUE(rig.start()) << rig.error;
  for (uint32_t i = 0; i < 3; ++i) {
    EXPECT_EQ(rig.banks[0]->driveState(i), cia::DriveState::kOperationEnabled) << i;
  }
  EXPECT_FALSE(rig.hal->capabilities().damp);
  const double dt = 1.0 / 500.0;
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {
    for (uint32_t i = 0; i < 3; ++i)
      rig.cmd.position[i] = 0.2 * std::sin(2.0 * 3.14159265 * 0.5 * k * dt + i);
    rig.tick();
    if (k > 200) {
      for (uint32_t i = 0; i < 3; ++i) {
        worst =
            std::max(worst, std::abs(rig.state.position[i] -
                                     0.2 * std::sin(2.0 * 3.14159265 * 0.5 * (k - 2) * dt + i)));
      }
    }
  }
  EXPECT_LT(worst, 0.03);
  EXPECT_FALSE(rig.hal->counters().fault_latched.load())
      << ::testing::PrintToString(rig.logLines());
  EXPECT_EQ(rig.hal->counters().motors[1].missed_replies.load(), 0U);

  rig.banks[0]->addFault(parseSimFault("motor_error:y:0:0:" + std::to_string(0x2310)).value());
  for (int k = 0; k < 300; ++k)
    rig.tick();
  const auto& c = rig.hal->counters();
  EXPECT_TRUE(c.fault_latched.load());
  EXPECT_EQ(static_cast<CanFaultCause>(c.motors[1].fault_cause.load()), CanFaultCause::kEmcy);
  EXPECT_EQ(c.motors[1].emcy.load(), 1U);
  EXPECT_EQ(rig.countLines({"FAULT motor 'y' (bus0 node 2, cia402)", "emergency message",
                            "code 0x2310 (continuous overcurrent)", "safe state: damp"}),
            1U);
  // Safe state: the healthy drives were quick-stopped, then disabled; the faulted one stays in
  // Fault (the HAL never resets a fault on its own).
  EXPECT_EQ(rig.banks[0]->driveState(0), cia::DriveState::kSwitchOnDisabled);
  EXPECT_EQ(rig.banks[0]->driveState(2), cia::DriveState::kSwitchOnDisabled);
  EXPECT_EQ(rig.banks[0]->driveState(1), cia::DriveState::kFault);
  ASSERT_TRUE(rig.hal->deactivate());
  rig.pump();  // deliver the final NMT frames
  EXPECT_EQ(rig.banks[0]->nmtState(0), cia::NmtState::kPreOperational);
}

}  // namespace
}  // namespace drift::hal
