// Signals of a real driftd: SIGTERM during motion reaches the safe state and exits 0; a second
// SIGTERM during the shutdown does not skip the safe state; SIGHUP reloads what is live and
// refuses, by key, what is not.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "rt/shm_segment.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"
#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

double maxCommandedSpeed(const rt::ShmSegment& seg, int samples) {
  // |q_cmd| change between StateBoard samples 10 ms apart: is the robot commanded to move?
  rt::StateBoard board(seg.state());
  rt::StateSnapshot a, b;
  double v = 0.0;
  for (int i = 0; i < samples; ++i) {
    if (!board.read(a)) continue;
    ::usleep(10'000);
    if (!board.read(b) || b.tick == a.tick) continue;
    const double dt = static_cast<double>(b.tick - a.tick) / 1000.0;
    for (uint32_t j = 0; j < a.state.joints; ++j)
      v = std::max(v, std::abs(b.command[j] - a.command[j]) / dt);
  }
  return v;
}

TEST(DriftdSignals, SigtermDuringMotionReachesTheSafeStateAndExitsZero) {
  Daemon d("sigterm");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  auto seg = rt::ShmSegment::open(d.shm(), false);  // stays mapped after driftd unlinks it
  ASSERT_TRUE(seg.ok()) << seg.error();
  // "During motion": the trajectory moves the arm (the approach segment, then the waypoints).
  ASSERT_TRUE(waitFor([&] { return maxCommandedSpeed(*seg, 5) > 0.01; }, 60.0))
      << "the robot never moved";

  const auto code = d.stop(SIGTERM, 60.0);
  ASSERT_TRUE(code.has_value()) << "driftd did not exit";
  EXPECT_EQ(*code, 0) << d.log();
  const std::string rep = readFile(d.report());
  EXPECT_NE(rep.find("\"safe_stop\":true"), std::string::npos) << rep;
  EXPECT_EQ(jsonNumber(rep, "signals_during_shutdown").value_or(-1), 0);
  EXPECT_EQ(jsonString(rep, "lifecycle").value_or(""), "active") << rep;
  EXPECT_NE(d.log().find("received SIGTERM: stopping safely"), std::string::npos);
  EXPECT_NE(d.log().find("safe stop reached (standstill)"), std::string::npos) << d.log();
  EXPECT_NE(d.log().find("-> inactive (HAL 'sim' deactivated)"), std::string::npos) << d.log();
  // The executor's last published state is still in the (unlinked) mapping.
  rt::StateSnapshot last;
  ASSERT_TRUE(rt::StateBoard(seg->state()).read(last));
  EXPECT_GT(last.tick, 0U);
}

TEST(DriftdSignals, SecondSigtermDuringShutdownDoesNotSkipTheSafeState) {
  // A long deceleration keeps the shutdown open long enough to land the second SIGTERM in it.
  Daemon d("sigterm2", {{"decelerate_time_s: 0.2", "decelerate_time_s: 3.0"}});
  ASSERT_TRUE(d.waitMoving()) << d.log();
  ::kill(d.pid(), SIGTERM);
  // Only after driftd took the first one (pending signals of one kind merge into one).
  ASSERT_TRUE(d.waitLog("received SIGTERM: stopping safely")) << d.log();
  ::kill(d.pid(), SIGTERM);
  const auto code = d.stop(SIGTERM, 60.0);  // and a third for good measure
  ASSERT_TRUE(code.has_value()) << "driftd did not exit";
  EXPECT_EQ(*code, 0) << d.log();
  const std::string rep = readFile(d.report());
  EXPECT_NE(rep.find("\"safe_stop\":true"), std::string::npos) << rep;
  // The extra signals arrived during the safe stop, were counted, and did not cut it short.
  EXPECT_GE(jsonNumber(rep, "signals_during_shutdown").value_or(0), 1) << rep << d.log();
  EXPECT_NE(d.log().find("SIGTERM during shutdown: the safe stop continues"), std::string::npos)
      << d.log();
  const size_t again = d.log().find("SIGTERM during shutdown");
  const size_t reached = d.log().find("safe stop reached (standstill)");
  ASSERT_NE(reached, std::string::npos) << d.log();
  EXPECT_LT(again, reached) << "the second SIGTERM must land before the standstill";
}

TEST(DriftdSignals, SighupReloadsLiveKeysAndRefusesTheRestByName) {
  Daemon d("sighup");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  // Edit the running config: a live key (status period), a new logging section, and a joint
  // limit, which is not live in the executor.
  std::string text = readFile(d.config());
  auto sub = [&](const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  sub("status_period_s: 1.0", "status_period_s: 0.5");
  sub("velocity_limit: 2.5", "velocity_limit: 2.4");
  text += "\nlogging:\n  level: debug\n";
  { std::ofstream(d.config()) << text; }
  ::kill(d.pid(), SIGHUP);
  ASSERT_TRUE(d.waitLog("SIGHUP: refused to reload")) << d.log();
  const std::string log = d.log();
  EXPECT_NE(log.find("SIGHUP: reloaded logging.level, telemetry.status_period_s"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("refused to reload robot.joints[2].velocity_limit:"), std::string::npos)
      << log;
  // A broken file is refused as a whole and the daemon keeps running.
  { std::ofstream(d.config()) << "robot: [this is not a robot\n"; }
  ::kill(d.pid(), SIGHUP);
  ASSERT_TRUE(d.waitLog("reload failed, keeping the running configuration")) << d.log();
  EXPECT_EQ(d.ctl({"status"}).code, 0);
  const auto code = d.stop(SIGTERM);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << d.log();
  EXPECT_EQ(jsonNumber(readFile(d.report()), "reloads").value_or(0), 1);
}

}  // namespace
}  // namespace drift::ops_test
