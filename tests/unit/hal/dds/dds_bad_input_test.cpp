// Bad input from the robot side, each handled (never passed to the executor) and counted:
// bad CRC, bad header, wrong-sized samples, NaN in state, clock jumps in source timestamps,
// a second publisher on the command topic, and robot-reported faults.

#include <gtest/gtest.h>

#include <cmath>

#include "hal/dds/dds_hal.hpp"
#include "tests/unit/hal/dds/dds_test_support.hpp"

namespace drift::hal {
namespace {

using test::PeerRunner;
using test::Spec;

auto hold = [](uint32_t i, double) { return 0.1 * (i + 1); };

struct Fixture {
  explicit Fixture(const Spec& s, PeerOptions opt = {}) : cfg(test::makeConfig(s)), peer(cfg, opt) {
    hal = test::makeHal(cfg);
    auto c = hal->configure();
    if (!c) throw std::runtime_error(c.error());
    auto a = hal->activate();
    if (!a) throw std::runtime_error(a.error());
  }
  ~Fixture() { (void)hal->deactivate(); }
  // Drives until `cond` holds on the counters (or a generous timeout); checks that no
  // non-finite value ever came out of read().
  test::DriveStats driveUntil(const std::function<bool(const DdsHalCounters&)>& cond) {
    bool finite = true;
    auto st = test::drive(*hal, cfg, 20.0, hold, [&](const test::DriveStats& d) {
      for (uint32_t i = 0; i < d.last.joints; ++i)
        finite = finite && std::isfinite(d.last.position[i]);
      return cond(hal->counters());
    });
    EXPECT_TRUE(finite) << "a non-finite state reached the RT side";
    return st;
  }
  config::Config cfg;
  PeerRunner peer;
  std::unique_ptr<DdsHal> hal;
};

Spec spec(const char* profile, uint32_t domain) {
  test::useLoopbackEnv();
  Spec s;
  s.profile = profile;
  s.domain = domain;
  return s;
}

void injectAfterActivation(Fixture& f, PeerFault fault, uint32_t every) {
  f.peer.peer().setFault(fault, every);
}

TEST(DdsBadInput, UnitreeHgBadCrcDroppedAndCounted) {
  Fixture f(spec("unitree_hg", 31));
  injectAfterActivation(f, PeerFault::kBadCrc, 2);
  auto st = f.driveUntil(
      [](const DdsHalCounters& c) { return c.bad_crc >= 20 && c.samples_accepted > 40; });
  const auto c = f.hal->counters();
  EXPECT_GE(c.bad_crc, 20U);
  EXPECT_EQ(st.stale, 0U) << "the good half of the samples keeps the state fresh";
  EXPECT_EQ(c.samples_received, c.samples_accepted + c.bad_crc);
}

TEST(DdsBadInput, UnitreeGoBadCrcAndBadHeader) {
  Fixture f(spec("unitree_go", 32));
  injectAfterActivation(f, PeerFault::kBadCrc, 3);
  f.driveUntil([](const DdsHalCounters& c) { return c.bad_crc >= 10; });
  f.peer.peer().setFault(PeerFault::kBadHeader, 3);
  f.driveUntil([](const DdsHalCounters& c) { return c.bad_header >= 10; });
  const auto c = f.hal->counters();
  EXPECT_GE(c.bad_crc, 10U);
  EXPECT_GE(c.bad_header, 10U);
}

TEST(DdsBadInput, Ros2WrongSizedJointStateDropped) {
  Fixture f(spec("ros2_control", 33));
  injectAfterActivation(f, PeerFault::kWrongSize, 2);
  auto st = f.driveUntil([](const DdsHalCounters& c) { return c.wrong_size >= 20; });
  EXPECT_GE(f.hal->counters().wrong_size, 20U);
  EXPECT_EQ(st.stale, 0U);
}

TEST(DdsBadInput, NativeWrongJointCountDropped) {
  Fixture f(spec("drift_native", 34));
  injectAfterActivation(f, PeerFault::kWrongSize, 2);
  f.driveUntil([](const DdsHalCounters& c) { return c.wrong_size >= 20; });
  EXPECT_GE(f.hal->counters().wrong_size, 20U);
}

class NanProfiles : public ::testing::TestWithParam<std::pair<const char*, uint32_t>> {};

TEST_P(NanProfiles, NanStateNeverReachesRtAndPersistentNanGoesStale) {
  Fixture f(spec(GetParam().first, GetParam().second));
  injectAfterActivation(f, PeerFault::kNan, 2);
  f.driveUntil([](const DdsHalCounters& c) { return c.nan >= 20; });
  EXPECT_GE(f.hal->counters().nan, 20U);
  // Every state NaN: nothing valid arrives, so the HAL reports stale (-> executor safe state).
  f.peer.peer().setFault(PeerFault::kNan, 1);
  auto st = f.driveUntil([&](const DdsHalCounters& c) { return c.stale_events > 0; });
  EXPECT_GT(st.stale, 0U);
  EXPECT_EQ(f.hal->counters().stale_events, 1U);
}

INSTANTIATE_TEST_SUITE_P(Profiles, NanProfiles,
                         ::testing::Values(std::make_pair("unitree_hg", 35),
                                           std::make_pair("ros2_control", 36),
                                           std::make_pair("drift_native", 37)),
                         [](const auto& tp) { return std::string(tp.param.first); });

class ClockJumpProfiles : public ::testing::TestWithParam<std::pair<const char*, uint32_t>> {};

TEST_P(ClockJumpProfiles, SourceClockJumpsCountedStateStaysFresh) {
  Fixture f(spec(GetParam().first, GetParam().second));
  injectAfterActivation(f, PeerFault::kClockJump, 50);  // +10 s every 50 states
  auto st = f.driveUntil([](const DdsHalCounters& c) { return c.clock_jumps >= 3; });
  EXPECT_GE(f.hal->counters().clock_jumps, 3U);
  // Staleness is judged on the daemon's own clock: a jumping robot clock is not stale.
  EXPECT_EQ(st.stale, 0U);
  EXPECT_GT(st.ok, 0U);
  EXPECT_EQ(f.hal->counters().out_of_order, 0U);
}

INSTANTIATE_TEST_SUITE_P(Profiles, ClockJumpProfiles,
                         ::testing::Values(std::make_pair("unitree_hg", 38),
                                           std::make_pair("ros2_control", 39),
                                           std::make_pair("drift_native", 40)),
                         [](const auto& tp) { return std::string(tp.param.first); });

TEST(DdsBadInput, SecondCommandPublisherIsDetectedBothSides) {
  PeerOptions opt;
  opt.second_publisher = true;
  Fixture f(spec("drift_native", 41), opt);
  auto st = f.driveUntil([](const DdsHalCounters& c) { return c.foreign_writer_events > 0; });
  const auto c = f.hal->counters();
  EXPECT_GE(c.foreign_writer_events, 1U);
  EXPECT_GE(c.command_topic_writers, 2U);
  // Default policy (fault): the RT side sees kFault while the foreign writer is present.
  auto more = test::drive(*f.hal, f.cfg, 0.5, hold);
  EXPECT_GT(more.fault, 0U);
  EXPECT_EQ(more.ok, 0U);
  // The robot stays locked on to the daemon's writer and drops (counts) the other one.
  ASSERT_TRUE(test::waitFor([&] { return f.peer.peer().counters().foreign_commands > 10; }));
  const auto pc = f.peer.peer().counters();
  EXPECT_GT(pc.commands, 10U);
  EXPECT_GT(pc.second_publisher_writes, 0U);
  (void)st;
}

TEST(DdsBadInput, SecondCommandPublisherCountOnlyPolicy) {
  PeerOptions opt;
  opt.second_publisher = true;
  Spec s = spec("unitree_hg", 42);
  s.extra = "    foreign_command_writer: count\n";
  Fixture f(s, opt);
  f.driveUntil([](const DdsHalCounters& c) { return c.foreign_writer_events > 0; });
  auto more = test::drive(*f.hal, f.cfg, 0.5, hold);
  EXPECT_EQ(more.fault, 0U);
  EXPECT_GT(more.ok, 0U);
  EXPECT_GE(f.hal->counters().foreign_writer_events, 1U);
}

TEST(DdsBadInput, CommanderAlreadyPresentFaultsFromTheStart) {
  // Another process already writes rt/lowcmd when driftd starts: its first read is kFault, so
  // the executor refuses to activate instead of fighting the other commander.
  Spec s = spec("unitree_hg", 44);
  const auto cfg = test::makeConfig(s);
  auto dds = test::ddsSection(cfg);
  ASSERT_TRUE(dds.ok()) << dds.error();
  auto other = comms::dds::Participant::create(dds->participant);
  ASSERT_TRUE(other.ok()) << other.error();
  auto prof = makeWireProfile(dds.value(), cfg.robot);
  auto topic = other.value()->topic(prof->commandType(), dds->command_topic);
  ASSERT_TRUE(topic.ok()) << topic.error();
  auto writer = other.value()->writer(topic.value(), dds->command_qos);
  ASSERT_TRUE(writer.ok()) << writer.error();
  Fixture f(s);
  auto st =
      test::drive(*f.hal, f.cfg, 20.0, hold, [](const test::DriveStats& d) { return d.fault > 0; });
  EXPECT_GT(st.fault, 0U);
  EXPECT_EQ(f.hal->counters().foreign_writer_events, 1U);
  EXPECT_EQ(f.hal->counters().command_topic_writers, 2U);
}

TEST(DdsBadInput, NativeRobotFaultBitsReportKFault) {
  PeerOptions opt;
  opt.native_fault_bits = 0x4;
  Fixture f(spec("drift_native", 43), opt);
  auto st = test::drive(*f.hal, f.cfg, 0.5, hold);
  EXPECT_GT(st.fault, 0U);
  EXPECT_EQ(st.ok, 0U);
}

}  // namespace
}  // namespace drift::hal
