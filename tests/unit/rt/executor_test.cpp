// Executor tick logic against the simulated robot, tick by tick (no thread, no clock).
#include "rt/executor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "hal/sim/sim_robot.hpp"
#include "tests/support/alloc_guard.hpp"
#include "tests/support/test_config.hpp"

namespace drift::rt {
namespace {

// A HAL wrapper that records what reached the "motors" and can inject read faults.
class RecordingHal final : public hal::RobotHal {
 public:
  explicit RecordingHal(hal::RobotHal& inner) : inner_(inner) {}
  std::string name() const override { return "recording"; }
  hal::HalCapabilities capabilities() const override { return inner_.capabilities(); }
  Result<void> configure() override { return inner_.configure(); }
  Result<void> activate() override { return inner_.activate(); }
  Result<void> deactivate() override { return inner_.deactivate(); }
  hal::HalStatus read(hal::RobotState& s) noexcept override {
    const auto st = inner_.read(s);
    if (moved_) {
      for (uint32_t j = 0; j < s.joints; ++j)
        s.position[j] += move_by_;
    }
    last_read_ = s;
    return force_status_ != hal::HalStatus::kOk ? force_status_ : st;
  }
  hal::HalStatus write(const hal::Command& c) noexcept override {
    for (uint32_t j = 0; j < c.joints; ++j) {
      if (!std::isfinite(c.position[j]) || !std::isfinite(c.velocity[j])) nonfinite_ = true;
    }
    last_ = c;
    ++writes_;
    return inner_.write(c);
  }
  hal::HalStatus force_status_ = hal::HalStatus::kOk;
  bool moved_ = false;  // the robot reports its position shifted by move_by_ (a restarted robot)
  double move_by_ = 0.0;
  hal::Command last_{};
  hal::RobotState last_read_{};
  bool nonfinite_ = false;
  uint64_t writes_ = 0;

 private:
  hal::RobotHal& inner_;
};

class ExecutorTest : public ::testing::Test {
 protected:
  void build(const std::function<void(config::Config&)>& adjust = {}) {
    cfg_ = test::smallConfig();
    if (adjust) adjust(cfg_);
    auto s = ShmSegment::createAnonymous(segmentSpecFor(cfg_));
    ASSERT_TRUE(s.ok());
    seg_.emplace(std::move(s.value()));
    sim_ = std::make_unique<hal::SimRobot>(cfg_.robot, cfg_.hal.sim, cfg_.rates.motorHz());
    hal_ = std::make_unique<RecordingHal>(*sim_);
    ASSERT_TRUE(hal_->configure().ok());
    ASSERT_TRUE(hal_->activate().ok());
    exec_ = std::make_unique<Executor>(cfg_, *hal_, *seg_);
    ASSERT_TRUE(exec_->activate().ok());
    auto w = ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    writer_.emplace(std::move(w.value()));
  }
  void tick() {
    exec_->tickFromRT(tick_, 0, 0);
    exec_->noteTimingFromRT(0);
    ++tick_;
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i)
      tick();
  }
  int64_t step() const { return static_cast<int64_t>(tick_ / cfg_.rates.ticks_per_step); }
  // A chunk whose row i sets every joint to base + slope * i.
  PublishResult publishRamp(int64_t start, double base, double slope, uint32_t rows = 16,
                            uint32_t prefix = 0) {
    std::vector<float> v(rows * 3);
    for (uint32_t i = 0; i < rows; ++i) {
      for (uint32_t j = 0; j < 3; ++j)
        v[i * 3 + j] = static_cast<float>(base + slope * i);
    }
    ChunkMeta m;
    m.start_step = start;
    m.obs_step = start;
    m.prefix_len = prefix;
    return writer_->publish(m, v, rows, {});
  }
  const TelemetryBlock& tel() const { return *seg_->telemetry(); }

  config::Config cfg_;
  std::optional<ShmSegment> seg_;
  std::unique_ptr<hal::SimRobot> sim_;
  std::unique_ptr<RecordingHal> hal_;
  std::unique_ptr<Executor> exec_;
  std::optional<ChunkWriter> writer_;
  uint64_t tick_ = 0;
};

TEST_F(ExecutorTest, HoldsInitialPoseUntilFirstChunkWithoutCountingUnderruns) {
  build();
  ticks(50);
  EXPECT_EQ(tel().underruns.load(), 0U);
  EXPECT_EQ(tel().ticks.load(), 50U);
  for (uint32_t j = 0; j < 3; ++j)
    EXPECT_EQ(hal_->last_.position[j], 0.0);
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kActive);
}

TEST_F(ExecutorTest, LinearInterpolationBetweenRowsAndVelocityFeedForward) {
  build();
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01).ok());  // 0.01 rad per step = 0.5 rad/s
  tick();                                       // tick 0: step 0, u = 0
  EXPECT_NEAR(hal_->last_.position[0], 0.0, 1e-12);
  EXPECT_NEAR(hal_->last_.velocity[0], 0.5, 1e-6);  // rows are float32
  ticks(4);                                         // tick 4: step 0, u = 0.4
  EXPECT_NEAR(hal_->last_.position[0], 0.004, 1e-7);
  ticks(8);  // tick 12: step 1, u = 0.2
  EXPECT_NEAR(hal_->last_.position[1], 0.012, 1e-7);
  EXPECT_EQ(tel().adopted.load(), 1U);
  EXPECT_EQ(tel().current_seq.load(), 1U);
  EXPECT_EQ(tel().last_delay.load(), 0);
}

TEST_F(ExecutorTest, TracksChunksOnTheSimulatedRobot) {
  build();
  // 15 chunks of a slow ramp, each published ahead of time, overlapping the previous one.
  for (int c = 0; c < 15; ++c) {
    ASSERT_TRUE(publishRamp(c * 8, 0.0 + 0.005 * c * 8, 0.005).ok());
    ticks(80);
  }
  EXPECT_EQ(tel().adopted.load(), 15U);
  EXPECT_EQ(tel().underruns.load(), 0U);
  const double target = 0.005 * (static_cast<double>(tick_ - 1) / 10.0);
  EXPECT_NEAR(sim_->trueState().position[0], target, 0.01);
  EXPECT_LT(tel().max_tracking_error.load(), 0.02);
}

TEST_F(ExecutorTest, UnderrunHoldsLastCommandAndIsCountedOnce) {
  build();
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01, 4).ok());
  ticks(40);  // steps 0..3
  const double last = hal_->last_.position[0];
  ticks(30);  // steps 4..6: no rows
  EXPECT_EQ(tel().underruns.load(), 1U);
  EXPECT_EQ(tel().underrun_ticks.load(), 30U);
  EXPECT_NEAR(hal_->last_.position[0], last, 1e-12);
  EXPECT_EQ(hal_->last_.velocity[0], 0.0);
  // The next chunk ends the underrun.
  ASSERT_TRUE(publishRamp(step(), last, 0.0).ok());
  ticks(10);
  EXPECT_EQ(tel().underruns.load(), 1U);
  EXPECT_EQ(tel().adopted.load(), 2U);
}

TEST_F(ExecutorTest, DecelerateUnderrunRampsVelocityToZero) {
  build([](config::Config& c) {
    c.executor.underrun = config::UnderrunPolicy::kDecelerate;
    c.executor.decelerate_time_s = 0.1;
  });
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01).ok());
  ticks(75);  // moving at 0.5 rad/s through step 7
  // Row 8 goes bad: the chunk is dropped mid-motion and the underrun policy takes over.
  seg_->slotRows(seg_->header()->hazard[0].load())[8 * 3] = std::nanf("");
  ticks(7);
  EXPECT_EQ(tel().underruns.load(), 1U);
  const double v_early = std::abs(hal_->last_.velocity[0]);
  EXPECT_GT(v_early, 0.3);  // still moving right after the chunk was lost
  EXPECT_LT(v_early, 0.5);  // but slowing down
  ticks(60);                // > decelerate_time_s at 500 Hz
  EXPECT_EQ(hal_->last_.velocity[0], 0.0);
  const double p = hal_->last_.position[0];
  ticks(10);
  EXPECT_EQ(hal_->last_.position[0], p);  // then holds
}

TEST_F(ExecutorTest, SafetyFilterEnforcesLimits) {
  build();
  // Joint c: limits [-1, 1], velocity limit 1 rad/s -> at most 0.002 rad per 500 Hz tick. 1.04
  // is inside the rejection margin (0.05), so the chunk runs and the filter clamps it.
  for (int c = 0; c < 250; ++c) {  // 5 s of chunks just past joint c's limit
    ASSERT_TRUE(publishRamp(step(), 1.04, 0.0).ok());
    ticks(10);
  }
  EXPECT_NEAR(hal_->last_.position[2], 1.0, 1e-12);
  EXPECT_NEAR(hal_->last_.position[0], 1.04, 1e-6);  // float row, inside a's limits
  EXPECT_GT(tel().safety_clamps.load(), 0U);
  EXPECT_EQ(tel().rejected[static_cast<uint32_t>(RejectReason::kOutOfLimits)].load(), 0U);
  EXPECT_LE(sim_->trueState().position[2], 1.0);
}

TEST_F(ExecutorTest, SafetyFilterRateLimitsSteps) {
  build();
  ASSERT_TRUE(publishRamp(0, 0.8, 0.0).ok());
  tick();
  EXPECT_NEAR(hal_->last_.position[2], 0.002, 1e-12);  // 1 rad/s * 2 ms
  EXPECT_NEAR(hal_->last_.position[0], 0.01, 1e-12);   // 5 rad/s * 2 ms
}

TEST_F(ExecutorTest, NonFiniteRowNeverReachesTheMotors) {
  build();
  ASSERT_TRUE(publishRamp(0, 0.1, 0.0).ok());
  ticks(5);
  // Corrupt row 3 behind the writer's back (as a foreign process could).
  const uint32_t slot = seg_->header()->hazard[0].load();
  seg_->slotRows(slot)[3 * 3 + 0] = std::nanf("");
  ticks(100);
  EXPECT_FALSE(hal_->nonfinite_);
  EXPECT_EQ(tel().rejected[static_cast<uint32_t>(RejectReason::kNonFinite)].load(), 1U);
  EXPECT_EQ(tel().underruns.load(), 1U);
}

TEST_F(ExecutorTest, EstopLatchesSafeStateUntilReset) {
  build();
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01).ok());
  ticks(20);
  const uint64_t epoch0 = seg_->header()->epoch.load();
  exec_->requestEstop();
  ticks(200);
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kFault);
  EXPECT_EQ(exec_->fault(), FaultCode::kEstop);
  EXPECT_EQ(seg_->header()->epoch.load(), epoch0 + 1);
  EXPECT_EQ(hal_->last_.velocity[0], 0.0);
  // Chunks are not executed while faulted, and old-epoch chunks never again.
  const double held = hal_->last_.position[0];
  ASSERT_TRUE(publishRamp(step(), 0.5, 0.0).ok());
  ticks(50);
  EXPECT_EQ(hal_->last_.position[0], held);
  exec_->requestReset();
  ticks(1);
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kActive);
  EXPECT_EQ(exec_->fault(), FaultCode::kNone);
  ticks(20);
  EXPECT_EQ(tel().rejected[static_cast<uint32_t>(RejectReason::kStaleEpoch)].load(), 1U);
  ASSERT_TRUE(publishRamp(step(), held, 0.0).ok());
  ticks(20);
  EXPECT_EQ(tel().current_seq.load(), 3U);
  EXPECT_EQ(tel().resets.load(), 1U);
}

TEST_F(ExecutorTest, HalFaultAndStaleLatchFaults) {
  build();
  hal_->force_status_ = hal::HalStatus::kStale;
  tick();
  EXPECT_EQ(exec_->fault(), FaultCode::kHalStale);
  hal_->force_status_ = hal::HalStatus::kOk;
  exec_->requestReset();
  tick();
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kActive);
  hal_->force_status_ = hal::HalStatus::kFault;
  tick();
  EXPECT_EQ(exec_->fault(), FaultCode::kHalFault);
  EXPECT_EQ(tel().faults.load(), 2U);
}

// A robot that comes back after being stale (restarted elsewhere) is held where it stands, not
// told to return to the pose held when it vanished; it stays in the fault until a reset.
TEST_F(ExecutorTest, HoldPoseIsReseededWhenAStaleRobotReturns) {
  build([](config::Config& c) { c.executor.fault_state = config::SafeState::kHold; });
  ticks(5);
  const double held = hal_->last_.position[0];
  hal_->force_status_ = hal::HalStatus::kStale;
  ticks(3);
  EXPECT_EQ(exec_->fault(), FaultCode::kHalStale);
  EXPECT_DOUBLE_EQ(hal_->last_.position[0], held) << "while stale the hold pose stays";
  hal_->force_status_ = hal::HalStatus::kOk;
  hal_->moved_ = true;
  hal_->move_by_ = 0.4;
  tick();
  // The command of the first fresh tick is the position measured in that tick (exactly: the
  // hold copies it); the old pose is about 0.4 away.
  EXPECT_DOUBLE_EQ(hal_->last_.position[0], hal_->last_read_.position[0]);
  EXPECT_GT(std::abs(hal_->last_.position[0] - held), 0.3);
  EXPECT_EQ(exec_->fault(), FaultCode::kHalStale) << "motion resumes only on a reset";
}

TEST_F(ExecutorTest, ConsecutiveOverrunsLatchAFault) {
  build();  // overrun_limit: 3
  exec_->noteTimingFromRT(1);
  exec_->noteTimingFromRT(2);
  exec_->noteTimingFromRT(0);  // on time: the run is broken
  exec_->noteTimingFromRT(1);
  exec_->noteTimingFromRT(1);
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kActive);
  exec_->noteTimingFromRT(1);
  EXPECT_EQ(exec_->fault(), FaultCode::kOverruns);
  EXPECT_EQ(tel().overruns.load(), 6U);
  EXPECT_EQ(tel().max_consecutive_overruns.load(), 3U);
}

// The executor copies the config values it uses: a later change of the Config object (a
// SIGHUP reload replaces it) cannot reach the running loop.
TEST_F(ExecutorTest, ConfigChangedAfterConstructionDoesNotReachTheLoop) {
  build();                  // kp 100 / kd 4 on joint 0, overrun_limit 3
  cfg_ = config::Config{};  // the object the executor was built from is gone
  ticks(5);
  EXPECT_EQ(hal_->last_.kp[0], 100.0);
  EXPECT_EQ(hal_->last_.kd[0], 4.0);
  for (int i = 0; i < 2; ++i)
    exec_->noteTimingFromRT(1);
  EXPECT_EQ(exec_->lifecycle(), Lifecycle::kActive);
  exec_->noteTimingFromRT(1);
  EXPECT_EQ(exec_->fault(), FaultCode::kOverruns) << "the copied overrun_limit (3) still applies";
}

TEST_F(ExecutorTest, SafeStopReachesStandstill) {
  build([](config::Config& c) { c.executor.decelerate_time_s = 0.05; });
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01).ok());
  ticks(30);
  exec_->requestSafeStop();
  ticks(5);
  EXPECT_FALSE(exec_->safeStopped());
  ticks(40);
  EXPECT_TRUE(exec_->safeStopped());
  EXPECT_EQ(hal_->last_.velocity[0], 0.0);
}

TEST_F(ExecutorTest, LatenessHistogramBins) {
  build();
  exec_->tickFromRT(0, 1'000'000, 1'000'000 + 3'500);      // 3.5 us late
  exec_->tickFromRT(1, 2'000'000, 2'000'000 + 5'000'000);  // 5 ms late: overflow bin
  EXPECT_EQ(tel().lateness_hist[3].load(), 1U);
  EXPECT_EQ(tel().lateness_hist[kLatencyBins - 1].load(), 1U);
  EXPECT_EQ(tel().max_lateness_ns.load(), 5'000'000);
}

// The RT path must not allocate: ticks with adoptions, interpolation, underruns, faults, resets.
TEST_F(ExecutorTest, TickNeverAllocates) {
  if (!test::allocCountingAvailable())
    GTEST_SKIP() << "allocation counting is off under sanitizers";
  build([](config::Config& c) { c.executor.interpolation = config::Interpolation::kCubic; });
  ASSERT_TRUE(publishRamp(0, 0.0, 0.01).ok());
  ticks(5);  // warm-up
  uint64_t allocs = 0;
  for (int round = 0; round < 20; ++round) {
    ASSERT_TRUE(publishRamp(step(), 0.01 * static_cast<double>(step()), 0.01)
                    .ok());  // published outside the guard
    test::AllocGuard g;
    ticks(60);
    if (round == 5) exec_->requestEstop();
    if (round == 6) exec_->requestReset();
    allocs += g.count();
  }
  {
    test::AllocGuard g;
    ticks(300);  // underrun path
    allocs += g.count();
  }
  EXPECT_GT(tel().adopted.load(), 15U);
  EXPECT_EQ(tel().underruns.load(), 1U);
  EXPECT_EQ(allocs, 0U);
}

TEST(AllocGuard, DetectsAnAllocation) {
  if (!test::allocCountingAvailable())
    GTEST_SKIP() << "allocation counting is off under sanitizers";
  test::AllocGuard g;
  auto* p = new std::vector<int>(100);  // NOLINT
  delete p;
  EXPECT_GE(g.count(), 2U);
}

}  // namespace
}  // namespace drift::rt
