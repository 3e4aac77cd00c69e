// DdsHal against the in-process peer, for every wire profile: activation, by-name / by-slot
// joint mapping, tracking, stale detection within the configured timeout and recovery.

#include "hal/dds/dds_hal.hpp"
#include "base/clock.hpp"

#include <gtest/gtest.h>

#include <ctime>

#include "tests/unit/hal/dds/dds_test_support.hpp"

namespace drift::hal {
namespace {

using test::PeerRunner;
using test::Spec;

struct ProfileCase {
  const char* profile;
  uint32_t domain;
  const char* extra;
};

class DdsHalProfile : public ::testing::TestWithParam<ProfileCase> {
 protected:
  void SetUp() override { test::useLoopbackEnv(); }
  Spec spec(uint32_t domain_offset) const {
    Spec s;
    s.profile = GetParam().profile;
    s.domain = GetParam().domain + domain_offset;
    s.names = {"hip", "knee", "ankle", "wrist"};
    s.extra = GetParam().extra;
    return s;
  }
};

TEST_P(DdsHalProfile, ActivatesMapsJointsAndTracks) {
  const auto cfg = test::makeConfig(spec(0));
  PeerRunner peer(cfg, PeerOptions{});
  auto hal = test::makeHal(cfg);
  ASSERT_TRUE(hal->configure().ok());
  auto act = hal->activate();
  ASSERT_TRUE(act.ok()) << act.error();

  // The first state is the peer's initial pose 0.1, 0.2, ... joint by joint (the ros2 peer
  // publishes its names in reverse order; Unitree slots come from motor_index).
  RobotState s{};
  ASSERT_EQ(hal->read(s), HalStatus::kOk);
  ASSERT_EQ(s.joints, 4U);
  for (uint32_t i = 0; i < 4; ++i)
    EXPECT_NEAR(s.position[i], 0.1 * (i + 1), 1e-5) << "joint " << i;

  auto target = [](uint32_t i, double) { return 0.5 - 0.3 * i; };
  const auto st = test::drive(*hal, cfg, 3.0, target);
  EXPECT_GT(st.ok, 50U);
  EXPECT_EQ(st.stale, 0U);
  EXPECT_EQ(st.fault, 0U);
  const RobotState truth = peer.peer().truth();
  for (uint32_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(truth.position[i], target(i, 0), 0.02) << "peer joint " << i;
    EXPECT_NEAR(st.last.position[i], target(i, 0), 0.02) << "measured joint " << i;
  }
  const DdsHalCounters c = hal->counters();
  EXPECT_GT(c.commands_written, 50U);
  EXPECT_GT(c.samples_accepted, 50U);
  EXPECT_EQ(c.bad_crc + c.bad_header + c.wrong_size + c.nan + c.bad_names, 0U);
  // A starved send thread (loaded machine) may fill the ring: every drop is counted and
  // reported to the caller as kError, nothing is lost silently.
  EXPECT_EQ(c.ring_full_drops, st.error);
  EXPECT_LE(c.commands_written + c.commands_coalesced, c.commands_pushed);
  EXPECT_EQ(c.foreign_writer_events, 0U);
  EXPECT_EQ(peer.peer().counters().foreign_commands, 0U);
  EXPECT_GT(peer.peer().counters().commands, 50U);
  ASSERT_TRUE(hal->deactivate().ok());
}

TEST_P(DdsHalProfile, StaleWithinTimeoutThenRecovers) {
  const auto cfg = test::makeConfig(spec(1));
  PeerRunner peer(cfg, PeerOptions{});
  auto hal = test::makeHal(cfg);
  ASSERT_TRUE(hal->configure().ok());
  ASSERT_TRUE(hal->activate().ok());
  auto hold = [](uint32_t i, double) { return 0.1 * (i + 1); };
  auto warm = test::drive(*hal, cfg, 0.5, hold);
  ASSERT_GT(warm.ok, 0U);

  peer.peer().setPublishing(false);
  int64_t first_stale_ns = 0;
  RobotState last_fresh{};
  auto st = test::drive(*hal, cfg, 20.0, hold, [&](const test::DriveStats& d) {
    if (d.stale > 0 && first_stale_ns == 0) {
      first_stale_ns = base::monotonicNs();
      // No fresh state in this drive at all: the newest one read is the warm-up's.
      last_fresh = d.ok > 0 ? d.last : warm.last;
    }
    return d.stale > 0;
  });
  ASSERT_GT(st.stale, 0U) << "the silent peer was never reported stale";
  const auto timeout_ns = static_cast<int64_t>(hal->config().state_timeout_s * 1e9);
  // Never early: stale only once the newest accepted state is older than the timeout.
  EXPECT_GE(first_stale_ns - last_fresh.stamp_ns, timeout_ns);
  // And promptly after (generous bound for a loaded CI machine).
  EXPECT_LT(first_stale_ns - last_fresh.stamp_ns, timeout_ns + 2'000'000'000LL);
  EXPECT_EQ(hal->counters().stale_events, 1U);
  // Stays stale while the peer is silent.
  auto silent = test::drive(*hal, cfg, 0.3, hold);
  EXPECT_EQ(silent.ok, 0U);
  EXPECT_GT(silent.stale, 0U);

  peer.peer().setPublishing(true);
  auto back =
      test::drive(*hal, cfg, 20.0, hold, [](const test::DriveStats& d) { return d.ok > 20; });
  EXPECT_GT(back.ok, 20U) << "no recovery after the peer came back";
  EXPECT_EQ(hal->counters().recoveries, 1U);
  EXPECT_EQ(hal->counters().stale_events, 1U);
  ASSERT_TRUE(hal->deactivate().ok());
}

INSTANTIATE_TEST_SUITE_P(
    Profiles, DdsHalProfile,
    ::testing::Values(
        ProfileCase{"unitree_hg", 11, "    unitree:\n      motor_index: [12, 3, 30, 0]\n"},
        ProfileCase{"unitree_go", 13, "    unitree:\n      motor_index: [19, 0, 7, 8]\n"},
        ProfileCase{"ros2_control", 15,
                    "    ros2:\n      controller: forward_position_controller\n"
                    "      command_joints: [wrist, ankle, hip, knee]\n"},
        ProfileCase{"drift_native", 17, ""}),
    [](const auto& tp) { return std::string(tp.param.profile); });

TEST(DdsHal, ActivateFailsWithoutRobot) {
  test::useLoopbackEnv();
  Spec s;
  s.domain = 20;
  s.extra = "";
  auto y = test::makeYaml(s);
  y.replace(y.find("activate_timeout_s: 20"), 22, "activate_timeout_s: 1");
  auto cfg = config::parseConfig(y, "/tmp/x.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  auto hal = test::makeHal(cfg.value());
  ASSERT_TRUE(hal->configure().ok());
  auto r = hal->activate();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no valid state on 'rt/drift/state'"), std::string::npos) << r.error();
  Command cmd{};
  cmd.joints = 3;
  EXPECT_EQ(hal->write(cmd), HalStatus::kError) << "write before activation must be refused";
}

TEST(DdsHal, PeerRestartIsAcceptedAsNewWriter) {
  test::useLoopbackEnv();
  Spec s;
  s.domain = 21;
  const auto cfg = test::makeConfig(s);
  auto hal = test::makeHal(cfg);
  auto hold = [](uint32_t i, double) { return 0.1 * (i + 1); };
  {
    PeerRunner peer(cfg, PeerOptions{});
    ASSERT_TRUE(hal->configure().ok());
    ASSERT_TRUE(hal->activate().ok());
    EXPECT_GT(test::drive(*hal, cfg, 0.5, hold).ok, 0U);
  }
  auto gone =
      test::drive(*hal, cfg, 20.0, hold, [](const test::DriveStats& d) { return d.stale > 0; });
  EXPECT_GT(gone.stale, 0U);
  // A new robot process restarts its sequence numbers at 1: accepted as a new writer.
  PeerRunner peer2(cfg, PeerOptions{});
  auto back =
      test::drive(*hal, cfg, 20.0, hold, [](const test::DriveStats& d) { return d.ok > 20; });
  EXPECT_GT(back.ok, 20U);
  const auto c = hal->counters();
  EXPECT_EQ(c.writer_changes, 1U);
  EXPECT_EQ(c.out_of_order, 0U);
  EXPECT_EQ(c.recoveries, 1U);
  ASSERT_TRUE(hal->deactivate().ok());
}

// A position command that holds the robot where `st` says it is.
Command holdAt(const RobotState& st) {
  Command cmd{};
  cmd.joints = st.joints;
  cmd.mode = CommandMode::kPosition;
  for (uint32_t i = 0; i < cmd.joints; ++i)
    cmd.position[i] = st.position[i];
  return cmd;
}

// The first position command after activation must start at the measured pose: one that would
// step farther than feedback.command_bound (0.1 rad) is withheld and reported as kError; once
// a command within the bound went out, the HAL leaves the motion to the executor.
TEST(DdsHal, FirstCommandFartherThanTheBoundIsWithheld) {
  test::useLoopbackEnv();
  Spec s;
  s.domain = 22;
  const auto cfg = test::makeConfig(s);
  PeerRunner peer(cfg, PeerOptions{});
  auto hal = test::makeHal(cfg);
  ASSERT_TRUE(hal->configure().ok());
  ASSERT_TRUE(hal->activate().ok());
  RobotState st{};
  ASSERT_EQ(hal->read(st), HalStatus::kOk);
  Command cmd = holdAt(st);
  cmd.position[1] = st.position[1] + 0.5;
  EXPECT_EQ(hal->write(cmd), HalStatus::kError);
  EXPECT_EQ(hal->counters().commands_withheld, 1U);
  EXPECT_EQ(hal->counters().commands_pushed, 0U);
  cmd.position[1] = st.position[1] + 0.05;
  EXPECT_EQ(hal->write(cmd), HalStatus::kOk);
  cmd.position[1] = st.position[1] + 0.5;  // the guard is off once a command went out
  EXPECT_EQ(hal->write(cmd), HalStatus::kOk);
  EXPECT_EQ(hal->counters().commands_withheld, 1U);
  EXPECT_EQ(hal->counters().commands_pushed, 2U);
  ASSERT_TRUE(hal->deactivate().ok());
}

// The benchmarks' round-trip wait: an echoing robot (native profile) wakes it once per command,
// exactly; with the robot's state paused it gives up at its timeout.
TEST(DdsHal, WaitForRoundTripWakesOnTheEchoAndTimesOut) {
  test::useLoopbackEnv();
  Spec s;
  s.domain = 23;
  const auto cfg = test::makeConfig(s);
  PeerOptions opt;
  opt.echo = true;
  PeerRunner peer(cfg, opt);
  auto hal = test::makeHal(cfg);
  ASSERT_TRUE(hal->configure().ok());
  ASSERT_TRUE(hal->activate().ok());
  RobotState st{};
  ASSERT_EQ(hal->read(st), HalStatus::kOk);
  Command cmd = holdAt(st);
  // The peer's idle states (before the first command) echo no command: no round trip yet.
  EXPECT_EQ(hal->counters().round_trips, 0U);
  for (uint64_t k = 0; k < 5; ++k) {
    ASSERT_EQ(hal->write(cmd), HalStatus::kOk);
    ASSERT_TRUE(hal->waitForRoundTrip(k, 20'000'000'000)) << "command " << k;
    EXPECT_EQ(hal->counters().round_trips, k + 1);
  }
  peer.peer().setPublishing(false);
  ASSERT_EQ(hal->write(cmd), HalStatus::kOk);
  EXPECT_FALSE(hal->waitForRoundTrip(5, 200'000'000));
  EXPECT_EQ(hal->counters().round_trips, 5U);
  EXPECT_EQ(peer.peer().counters().commands, 6U);
  ASSERT_TRUE(hal->deactivate().ok());
}

}  // namespace
}  // namespace drift::hal
