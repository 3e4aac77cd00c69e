// Interpolation, safety filter and telemetry summaries.
#include <gtest/gtest.h>

#include <cmath>

#include "rt/interpolation.hpp"
#include "rt/rt_loop.hpp"
#include "rt/safety_filter.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/test_config.hpp"

namespace drift::rt {
namespace {

TEST(Interpolation, HoldLinearCubic) {
  const float rm1[1] = {0.0f};
  const float r0[1] = {1.0f};
  const float r1[1] = {2.0f};
  const float r2[1] = {3.0f};
  double p = 0;
  double v = 0;
  interpolateRow(config::Interpolation::kHold, rm1, r0, r1, r2, 0.5, 50.0, 1, &p, &v);
  EXPECT_EQ(p, 1.0);
  EXPECT_EQ(v, 0.0);
  interpolateRow(config::Interpolation::kLinear, nullptr, r0, r1, nullptr, 0.25, 50.0, 1, &p, &v);
  EXPECT_DOUBLE_EQ(p, 1.25);
  EXPECT_DOUBLE_EQ(v, 50.0);
  // On a straight line Catmull-Rom reproduces the line exactly.
  interpolateRow(config::Interpolation::kCubic, rm1, r0, r1, r2, 0.3, 50.0, 1, &p, &v);
  EXPECT_NEAR(p, 1.3, 1e-12);
  EXPECT_NEAR(v, 50.0, 1e-9);
  // End of chunk: holds the last row.
  interpolateRow(config::Interpolation::kCubic, rm1, r0, nullptr, nullptr, 0.7, 50.0, 1, &p, &v);
  EXPECT_EQ(p, 1.0);
  EXPECT_EQ(v, 0.0);
}

TEST(Interpolation, CubicIsContinuousAcrossRows) {
  const float r[5] = {0.0f, 1.0f, 0.5f, 2.0f, 2.5f};
  double p_end = 0, v_end = 0, p_start = 0, v_start = 0;
  interpolateRow(config::Interpolation::kCubic, &r[0], &r[1], &r[2], &r[3], 1.0 - 1e-9, 1.0, 1,
                 &p_end, &v_end);
  interpolateRow(config::Interpolation::kCubic, &r[1], &r[2], &r[3], &r[4], 0.0, 1.0, 1, &p_start,
                 &v_start);
  EXPECT_NEAR(p_end, p_start, 1e-6);
  EXPECT_NEAR(v_end, v_start, 1e-6);  // C1
}

TEST(SafetyFilter, ClampsPositionRateAccelerationEffortAndBlocksNonFinite) {
  config::RobotConfig robot;
  robot.joints.push_back({"j", -1.0, 1.0, 2.0, 100.0, 5.0, 10.0, 1.0});
  SafetyFilter f(robot, 0.01);
  const double q0 = 0.0;
  f.reset(&q0);
  hal::Command c;
  c.joints = 1;
  c.position[0] = 0.5;
  c.velocity[0] = 10.0;
  c.effort[0] = -9.0;
  c.kp[0] = 10.0;
  c.kd[0] = 1.0;
  FilterReport r = f.applyFromRT(c);
  // Acceleration limit: from rest, at most 100 * 0.01 = 1 rad/s after one tick -> 0.01 rad.
  EXPECT_NEAR(c.position[0], 0.01, 1e-12);
  EXPECT_EQ(c.velocity[0], 2.0);
  EXPECT_EQ(c.effort[0], -5.0);
  EXPECT_FALSE(r.nonfinite);
  EXPECT_GE(r.clamps, 3U);
  // 50 rad/s asked: the rate and then the acceleration limit; 10 rad/s and -9 Nm feed-forward.
  EXPECT_EQ(r.limits, kClampVelocity | kClampAcceleration | kClampFeedForward);
  for (int i = 0; i < 200; ++i) {
    c.position[0] = 0.5;  // a target at rest
    c.velocity[0] = 0.0;
    f.applyFromRT(c);
  }
  EXPECT_NEAR(c.position[0], 0.5, 1e-9);
  c.position[0] = std::nan("");
  c.velocity[0] = INFINITY;
  r = f.applyFromRT(c);
  EXPECT_TRUE(r.nonfinite);
  EXPECT_TRUE(std::isfinite(c.position[0]));
  EXPECT_NEAR(c.position[0], 0.5, 0.02);
  EXPECT_EQ(c.velocity[0], 0.0);
  for (int i = 0; i < 300; ++i) {
    c.position[0] = 3.0;
    c.velocity[0] = 0.0;
    r = f.applyFromRT(c);
  }
  EXPECT_EQ(c.position[0], 1.0);
  EXPECT_EQ(r.limits, kClampPosition);  // at the limit, at rest: only the position clamps
}

TEST(SafetyFilter, AccelerationLimitedStepDoesNotOvershootOrRing) {
  config::RobotConfig robot;
  robot.joints.push_back({"j", -2.0, 2.0, 2.0, 20.0, 5.0, 10.0, 1.0});
  SafetyFilter f(robot, 0.001);
  const double q0 = 0.0;
  f.reset(&q0);
  hal::Command c;
  c.joints = 1;
  c.kp[0] = 10.0;
  c.kd[0] = 1.0;
  double peak = 0.0;
  double prev_v = 0.0;
  for (int i = 0; i < 3000; ++i) {
    c.position[0] = 0.6;  // a step of the target (e.g. a replaced chunk), no velocity
    c.velocity[0] = 0.0;
    f.applyFromRT(c);
    peak = std::max(peak, c.position[0]);
    const double v = f.lastVelocity()[0];
    EXPECT_LE(std::abs(v - prev_v), 20.0 * 0.001 + 1e-9) << i;  // the acceleration limit holds
    prev_v = v;
  }
  EXPECT_NEAR(c.position[0], 0.6, 1e-6);  // arrives
  EXPECT_LT(peak, 0.6 + 2e-3);            // without overshoot beyond discretisation
  EXPECT_NEAR(f.lastVelocity()[0], 0.0, 1e-6);
}

TEST(SafetyFilter, AccelerationLimitDoesNotLagASmoothTarget) {
  config::RobotConfig robot;
  robot.joints.push_back({"j", -2.0, 2.0, 2.0, 20.0, 5.0, 10.0, 1.0});
  SafetyFilter f(robot, 0.001);
  const double q0 = 0.0;
  f.reset(&q0);
  hal::Command c;
  c.joints = 1;
  double max_err = 0.0;
  for (int i = 0; i < 4000; ++i) {
    const double t = i * 0.001;
    c.position[0] = 0.3 * std::sin(2.0 * t);  // 0.6 rad/s peak, 1.2 rad/s^2 peak
    c.velocity[0] = 0.6 * std::cos(2.0 * t);
    f.applyFromRT(c);
    if (i > 500) max_err = std::max(max_err, std::abs(c.position[0] - 0.3 * std::sin(2.0 * t)));
  }
  EXPECT_LT(max_err, 1e-3);
}

TEST(Telemetry, HistogramPercentiles) {
  std::array<uint64_t, 100> bins{};
  bins[10] = 98;  // [10, 11) us
  bins[50] = 1;
  bins[90] = 1;
  const LatencySummary s = summarizeHistogram(bins.data(), 100, 90.4);
  EXPECT_EQ(s.samples, 100U);
  EXPECT_EQ(s.p50_us, 11.0);
  EXPECT_EQ(s.p99_us, 51.0);
  EXPECT_NEAR(s.p999_us, 90.4, 1e-9);  // capped by the exact max
  EXPECT_EQ(s.max_us, 90.4);
  const LatencySummary e = summarizeHistogram(bins.data(), 0, 0);
  EXPECT_EQ(e.samples, 0U);
}

}  // namespace
}  // namespace drift::rt

TEST(RtCpus, NonRtThreadsDefaultToTheCpusTheExecutorLeaves) {
  const std::vector<int> online{0, 1, 2, 3};
  drift::config::RtConfig rt;
  EXPECT_EQ(drift::rt::nonRtCpus(rt, online), std::vector<int>{});  // nothing pinned
  rt.cpus = {3};
  EXPECT_EQ(drift::rt::nonRtCpus(rt, online), (std::vector<int>{0, 1, 2}));
  rt.cpus = {1, 3};
  EXPECT_EQ(drift::rt::nonRtCpus(rt, online), (std::vector<int>{0, 2}));
  rt.nonrt_cpus = {1};  // given: taken as it is, even on an RT CPU
  EXPECT_EQ(drift::rt::nonRtCpus(rt, online), std::vector<int>{1});
  rt.nonrt_cpus.clear();
  rt.cpus = online;  // no CPU left: no pinning rather than an empty mask
  EXPECT_EQ(drift::rt::nonRtCpus(rt, online), std::vector<int>{});
}
