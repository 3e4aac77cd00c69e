// Delay estimator, trigger, prefix snapshot, stitching strategies, epoch handling, sim features,
// and a closed loop in simulated time (executor + simulated robot + worker + scripted planner).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include "hal/sim/sim_robot.hpp"
#include "policy/worker/delay_estimator.hpp"
#include "policy/worker/sim_scene.hpp"
#include "policy/worker/worker_core.hpp"
#include "rt/executor.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/test_config.hpp"

namespace drift::policy {
namespace {

DelayEstimatorConfig est(DelayMethod m, uint32_t window = 8) {
  DelayEstimatorConfig c;
  c.method = m;
  c.window = window;
  c.initial_steps = 4;
  c.warmup = 1;
  c.min_samples = 3;
  return c;
}

TEST(DelayEstimator, ColdStartNeverUnderestimatesAndWarmupOutlierDoesNotPoison) {
  DelayEstimator e(est(DelayMethod::kMax));
  EXPECT_EQ(e.estimate(), 4U);   // configured guess
  e.addSample(50);               // first call: slow (warm-up)
  EXPECT_EQ(e.estimate(), 50U);  // not under-estimated while nothing else is known
  e.addSample(2);
  EXPECT_EQ(e.estimate(), 4U);  // fewer than min_samples: at least the guess
  e.addSample(3);
  e.addSample(2);
  EXPECT_EQ(e.estimate(), 3U);  // the warm-up outlier is not in the window
}

TEST(DelayEstimator, MaxOfLastNFollowsStepAndForgetsSpike) {
  DelayEstimator e(est(DelayMethod::kMax, 4));
  e.addSample(0);  // warm-up
  for (int i = 0; i < 4; ++i)
    e.addSample(3);
  EXPECT_EQ(e.estimate(), 3U);
  e.addSample(8);  // step up: immediately covered
  EXPECT_EQ(e.estimate(), 8U);
  e.addSample(3);
  e.addSample(3);
  e.addSample(3);
  EXPECT_EQ(e.estimate(), 8U);  // spike still inside the window of 4
  e.addSample(3);
  EXPECT_EQ(e.estimate(), 3U);  // and forgotten after it
}

TEST(DelayEstimator, QuantileIgnoresRareSpike) {
  auto c = est(DelayMethod::kQuantile, 16);
  c.quantile = 0.9;
  DelayEstimator e(c);
  e.addSample(0);
  for (int i = 0; i < 15; ++i)
    e.addSample(3);
  e.addSample(30);              // one spike in 16
  EXPECT_EQ(e.estimate(), 3U);  // nearest rank ceil(0.9 * 16) = 15 -> 3
  e.addSample(30);
  EXPECT_EQ(e.estimate(), 30U);  // two spikes in 16 reach rank 15
}

TEST(DelayEstimator, JacobsonKarelsConvergesOnStepWithMargin) {
  auto c = est(DelayMethod::kJacobsonKarels, 8);
  c.jk_k = 4.0;
  DelayEstimator e(c);
  e.addSample(0);
  for (int i = 0; i < 200; ++i)
    e.addSample(5);
  EXPECT_EQ(e.estimate(), 5U);  // rttvar decays to ~0
  e.addSample(9);
  EXPECT_GE(e.estimate(), 9U);  // a step up is covered by the variance term at once
  for (int i = 0; i < 200; ++i)
    e.addSample(9);
  EXPECT_EQ(e.estimate(), 9U);
}

class WorkerCoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rt::SegmentSpec spec;
    spec.horizon = 16;
    spec.dims = 3;
    spec.joints = 3;
    spec.capacity = 4;
    auto s = rt::ShmSegment::createAnonymous(spec);
    ASSERT_TRUE(s.ok());
    seg_.emplace(std::move(s.value()));
    auto w = rt::ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    writer_.emplace(std::move(w.value()));
    reader_.emplace(*seg_, config::LateChunkPolicy::kAccept);
    wc_.delay = est(DelayMethod::kMax);
    wc_.prefix_margin = 2;
    wc_.trigger_margin = 2;
  }
  void make() { core_ = std::make_unique<WorkerCore>(wc_, 16, 3, *writer_, true); }
  // Plans row i = base + i (all joints).
  void plan(WorkerRequest& r, float base) {
    for (uint32_t i = 0; i < 16; ++i) {
      for (uint32_t j = 0; j < 3; ++j)
        r.out[i * 3 + j] = base + static_cast<float>(i);
    }
  }
  void setStep(int64_t k) { seg_->telemetry()->current_step.store(k); }
  // Plays the executor at step k: adopts what covers k and shows it in the telemetry, then
  // lets the worker look (as its loop does every iteration).
  void adopt(int64_t k) {
    setStep(k);
    (void)reader_->pollFromRT(k, seg_->header()->epoch.load());
    seg_->telemetry()->current_seq.store(reader_->current().valid() ? reader_->current().seq : 0);
    core_->ingestAdoptions(*seg_->telemetry());
  }
  const rt::SlotHeader& latestSlot() const {
    return *seg_->slot(static_cast<uint32_t>(seg_->header()->latest.load() & 0xFF));
  }
  const float* latestRows() const {
    return seg_->slotRows(static_cast<uint32_t>(seg_->header()->latest.load() & 0xFF));
  }
  std::optional<rt::ShmSegment> seg_;
  std::optional<rt::ChunkWriter> writer_;
  std::optional<rt::ChunkReader> reader_;
  WorkerConfig wc_;
  std::unique_ptr<WorkerCore> core_;
  std::vector<double> q_ = {0.0, 0.0, 0.0};
};

TEST_F(WorkerCoreTest, AdaptiveTriggerAndCommittedPrefixIsCopiedBitForBit) {
  make();
  EXPECT_TRUE(core_->wantsRequest(0));  // nothing published yet
  WorkerRequest r;
  core_->begin(0, q_, r);
  EXPECT_EQ(r.prefix_len, 0U);  // empty queue: zero-prefix request
  EXPECT_EQ(core_->stats().zero_prefix.load(), 1U);
  plan(r, 0.1f);
  ASSERT_TRUE(core_->complete(r).published);
  EXPECT_FALSE(core_->wantsRequest(10));  // not adopted yet: what will run is unknown
  adopt(0);
  // d_est = 4 (cold start), margin 2: request when <= 6 rows are left, i.e. from step 10.
  EXPECT_FALSE(core_->wantsRequest(9));
  EXPECT_TRUE(core_->wantsRequest(10));
  setStep(10);
  core_->begin(10, q_, r);
  EXPECT_EQ(r.prefix_len, 6U);  // d_est + margin
  EXPECT_EQ(r.offset, 4U);
  for (uint32_t i = 0; i < 6; ++i)
    EXPECT_EQ(r.prefix[i * 3], 0.1f + static_cast<float>(10 + i));
  plan(r, 100.0f);  // a planner that ignores the prefix entirely
  const CompleteResult c = core_->complete(r);
  ASSERT_TRUE(c.published);
  EXPECT_EQ(core_->stats().prefix_mismatch.load(), 1U);
  EXPECT_EQ(latestSlot().start_step, 10);
  EXPECT_EQ(latestSlot().prefix_len, 6U);
  EXPECT_EQ(latestSlot().exec_offset, 4U);
  const float* rows = latestRows();
  for (uint32_t i = 0; i < 6; ++i) {
    const float expect = 0.1f + static_cast<float>(10 + i);
    EXPECT_EQ(std::memcmp(&rows[i * 3], &expect, sizeof expect), 0) << i;  // bit-identical
  }
  EXPECT_EQ(rows[6 * 3], 106.0f);  // the suffix is the planner's
}

TEST_F(WorkerCoreTest, PrefixPastTheOldChunkHoldsItsLastRowNeverZeros) {
  make();
  WorkerRequest r;
  core_->begin(0, q_, r);
  plan(r, 1.0f);
  ASSERT_TRUE(core_->complete(r).published);
  adopt(0);
  setStep(13);
  for (int i = 0; i < 5; ++i)
    core_->noteAdoption(7);  // d_est becomes 7
  core_->begin(13, q_, r);
  EXPECT_EQ(r.prefix_len, 9U);  // 7 + 2, although only 3 rows remain
  for (uint32_t i = 0; i < 9; ++i) {
    const float expect = i < 3 ? 1.0f + static_cast<float>(13 + i) : 1.0f + 15.0f;
    EXPECT_EQ(r.prefix[i * 3 + 1], expect) << i;
  }
}

TEST_F(WorkerCoreTest, OffsetBeyondPrefixIsClampedAndCounted) {
  wc_.prefix_policy = PrefixPolicy::kRemaining;
  make();
  WorkerRequest r;
  core_->begin(0, q_, r);
  plan(r, 0.0f);
  ASSERT_TRUE(core_->complete(r).published);
  adopt(0);
  for (int i = 0; i < 5; ++i)
    core_->noteAdoption(8);
  setStep(12);
  core_->begin(12, q_, r);  // 4 rows remain, d_est = 8
  EXPECT_EQ(r.prefix_len, 4U);
  EXPECT_EQ(r.offset, 4U);
  EXPECT_EQ(core_->stats().prefix_short.load(), 1U);
}

TEST_F(WorkerCoreTest, EpochResetWhileInFlightDiscardsTheResult) {
  make();
  WorkerRequest r;
  core_->begin(0, q_, r);
  plan(r, 0.0f);
  seg_->header()->epoch.fetch_add(1);  // reset / e-stop during inference
  const CompleteResult c = core_->complete(r);
  EXPECT_TRUE(c.discarded);
  EXPECT_FALSE(c.published);
  EXPECT_EQ(core_->stats().discarded_epoch.load(), 1U);
  EXPECT_EQ(seg_->header()->latest.load(), 0U);  // nothing reached the queue
  EXPECT_TRUE(core_->wantsRequest(1));
  core_->begin(1, q_, r);
  EXPECT_EQ(r.prefix_len, 0U);  // fresh start in the new epoch
}

TEST_F(WorkerCoreTest, PeriodTrigger) {
  wc_.trigger = TriggerMode::kPeriod;
  wc_.period_steps = 5;
  make();
  WorkerRequest r;
  core_->begin(3, q_, r);
  plan(r, 0.0f);
  ASSERT_TRUE(core_->complete(r).published);
  adopt(3);
  EXPECT_FALSE(core_->wantsRequest(7));
  EXPECT_TRUE(core_->wantsRequest(8));
}

TEST_F(WorkerCoreTest, BlendEnsembleAndDropDelayStrategies) {
  wc_.strategy = HandoffStrategy::kBlend;
  make();
  WorkerRequest r;
  core_->begin(0, q_, r);
  plan(r, 0.0f);  // old row i = i
  ASSERT_TRUE(core_->complete(r).published);
  adopt(0);
  setStep(13);
  core_->begin(13, q_, r);  // overlap with the old chunk: steps 13, 14, 15
  EXPECT_EQ(r.prefix_len, 0U);
  for (auto& v : r.out)
    v = 100.0f;
  ASSERT_TRUE(core_->complete(r).published);
  const float* rows = latestRows();
  EXPECT_FLOAT_EQ(rows[0], 0.75f * 13.0f + 0.25f * 100.0f);
  EXPECT_FLOAT_EQ(rows[3], 0.5f * 14.0f + 0.5f * 100.0f);
  EXPECT_FLOAT_EQ(rows[6], 0.25f * 15.0f + 0.75f * 100.0f);
  EXPECT_FLOAT_EQ(rows[9], 100.0f);

  wc_.strategy = HandoffStrategy::kEnsemble;
  wc_.ensemble_m = std::log(2.0);  // weights 1, 1/2 for the oldest and the next
  make();
  core_->begin(0, q_, r);
  for (auto& v : r.out)
    v = 3.0f;
  ASSERT_TRUE(core_->complete(r).published);
  core_->begin(4, q_, r);
  for (auto& v : r.out)
    v = 6.0f;
  ASSERT_TRUE(core_->complete(r).published);
  rows = latestRows();
  EXPECT_FLOAT_EQ(rows[0], (1.0f * 3.0f + 0.5f * 6.0f) / 1.5f);  // step 4: both predict
  EXPECT_FLOAT_EQ(rows[12 * 3], 6.0f);                           // step 16: only the new one

  wc_.strategy = HandoffStrategy::kDropDelay;
  make();
  core_->begin(20, q_, r);  // d_est = 4
  plan(r, 0.0f);
  ASSERT_TRUE(core_->complete(r).published);
  EXPECT_EQ(latestSlot().start_step, 24);
  EXPECT_EQ(latestSlot().rows, 12U);
  EXPECT_EQ(latestRows()[0], 4.0f);
}

// Synchronous: n = period_steps rows of a chunk run, then nothing is requested until the robot
// has run out of them; the next chunk has no prefix, starts where it arrives and holds n rows.
TEST_F(WorkerCoreTest, SynchronousRunsNRowsThenPlansFromTheHeldRobot) {
  wc_.strategy = HandoffStrategy::kSynchronous;
  wc_.trigger = TriggerMode::kPeriod;
  wc_.period_steps = 5;
  make();
  core_->setLockstep(true);
  EXPECT_TRUE(core_->wantsRequest(0));
  WorkerRequest r;
  core_->begin(0, q_, r);
  EXPECT_EQ(r.prefix_len, 0U);
  EXPECT_EQ(r.offset, 0U);
  plan(r, 0.0f);
  setStep(3);  // published at step 3 (a delay of 3 steps)
  ASSERT_TRUE(core_->complete(r).published);
  EXPECT_EQ(latestSlot().start_step, 3);  // from where it arrived: row 0 is the planned start
  EXPECT_EQ(latestSlot().obs_step, 0);
  EXPECT_EQ(latestSlot().rows, 5U);
  EXPECT_EQ(latestRows()[0], 0.0f);
  adopt(3);
  for (int64_t k = 3; k < 8; ++k)
    EXPECT_FALSE(core_->wantsRequest(k)) << k;  // rows 3..7 run
  EXPECT_TRUE(core_->wantsRequest(8));          // the robot holds: plan the next one
  setStep(8);
  core_->begin(8, q_, r);
  EXPECT_EQ(r.prefix_len, 0U);
  EXPECT_EQ(r.run_end, -1);  // nothing committed: no prefix to expire
  plan(r, 50.0f);
  setStep(30);  // a delay far past the trained maximum offset is not governed
  const CompleteResult c = core_->complete(r);
  ASSERT_TRUE(c.published);
  EXPECT_FALSE(c.governed);
  EXPECT_EQ(latestSlot().start_step, 30);
  EXPECT_EQ(latestSlot().obs_step, 8);
  EXPECT_EQ(latestRows()[4 * 3], 54.0f);
  // In real time the step may move on while the chunk is published: it starts at the next one.
  core_->setLockstep(false);
  adopt(30);
  setStep(35);
  core_->begin(35, q_, r);
  plan(r, 0.0f);
  ASSERT_TRUE(core_->complete(r).published);
  EXPECT_EQ(latestSlot().start_step, 36);
}

TEST(FailureBackoff, DoublesUpToTheBoundLogsPowersOfTwoAndResetsOnSuccess) {
  FailureBackoff b(5000, 100'000);
  std::vector<uint32_t> waits;
  std::vector<uint64_t> logged;
  for (int i = 0; i < 9; ++i) {
    waits.push_back(b.fail());
    if (b.logThisOne()) logged.push_back(b.consecutive());
  }
  EXPECT_EQ(waits, (std::vector<uint32_t>{5000, 10000, 20000, 40000, 80000, 100000, 100000, 100000,
                                          100000}));
  EXPECT_EQ(logged, (std::vector<uint64_t>{1, 2, 4, 8}));
  b.succeed();
  EXPECT_EQ(b.consecutive(), 0U);
  EXPECT_EQ(b.fail(), 5000U);
  for (int i = 0; i < 100; ++i)
    EXPECT_LE(b.fail(), 100'000U);  // no overflow however long it fails
}

TEST(SimFeatures, MatchTheDocumentedFormula) {
  const std::vector<double> goal = {0.5, -0.25};
  std::vector<float> tok(3 * 5);
  std::vector<uint8_t> img(3), valid(3);
  encodeSimFeatures(goal, 2, 2, 1, 5, tok, img, valid);
  // Image token 1, coordinate 3: n = 1 * 5 + 3 + 1 = 9.
  const double n = 9.0;
  const double dot =
      std::sin(12.9898 * n + 78.233) * 0.5 + std::sin(12.9898 * n + 78.233 * 2) * -0.25;
  const double f = 0.5 + 1.5 * (0.5 + 0.5 * std::sin(4.1414 * n));
  const double phi = 3.14159265 * std::sin(2.7183 * n);
  EXPECT_FLOAT_EQ(tok[1 * 5 + 3], static_cast<float>(std::cos(f * dot + phi)));
  EXPECT_FLOAT_EQ(tok[2 * 5 + 4], static_cast<float>(std::sin(0.5 * 3 * 5 + 1.3)));
  EXPECT_EQ(img[0], 1);
  EXPECT_EQ(img[1], 1);
  EXPECT_EQ(img[2], 0);
  EXPECT_EQ(valid[2], 1);
}

TEST(SimScene, AdvancesAfterHoldingTheGoal) {
  SceneConfig sc;
  sc.goals = {{0.0, 0.0}, {1.0, 1.0}};
  sc.goal_tolerance = 0.1;
  sc.goal_hold_s = 0.1;  // 5 steps at 50 Hz
  SimScene s(sc, 50.0);
  const std::vector<double> at0 = {0.05, -0.05};
  for (int k = 0; k < 5; ++k)
    EXPECT_FALSE(s.update(at0, k));
  EXPECT_TRUE(s.update(at0, 5));
  EXPECT_EQ(s.goalIndex(), 1U);
  EXPECT_EQ(s.featureSeq(), 2U);
  EXPECT_EQ(s.goalsReached(), 1U);
}

// Executor + simulated robot + worker (scripted planner) in simulated time: each request takes
// an injected latency of 3..7 steps. DrifOv prefix copy gives several hundred adoptions with no
// underrun, and every adoption inside its committed prefix has a seam of exactly zero.
TEST(ClosedLoop, PrefixCopyHasZeroSeamsInsideThePrefixAndNoUnderruns) {
  config::Config cfg = test::smallConfig();
  cfg.queue.horizon = 16;
  rt::SegmentSpec spec;
  spec.horizon = 16;
  spec.dims = 3;
  spec.joints = 3;
  spec.capacity = 4;
  auto seg = rt::ShmSegment::createAnonymous(spec);
  ASSERT_TRUE(seg.ok());
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  ASSERT_TRUE(sim.configure().ok());
  ASSERT_TRUE(sim.activate().ok());
  rt::Executor exec(cfg, sim, *seg);
  ASSERT_TRUE(exec.activate().ok());
  auto writer = rt::ChunkWriter::attach(*seg);
  ASSERT_TRUE(writer.ok());
  WorkerConfig wc;
  wc.planner = "scripted";
  wc.scene.goals = {{0.5, -0.5, 0.3}, {-0.4, 0.6, -0.2}, {0.0, 0.0, 0.0}};
  wc.scene.goal_tolerance = 0.05;
  wc.scene.goal_hold_s = 0.1;
  wc.delay.initial_steps = 8;
  ScriptedPlanner planner(wc, 16, 3, scriptedMaxStep(cfg));
  SimScene scene(wc.scene, cfg.rates.action_hz);
  WorkerCore core(wc, 16, 3, *writer, true);
  std::mt19937_64 rng(11);
  // The worker waits for the executor's decision on its newest chunk before the next request
  // (what will run must be known): one step in this step-granular loop (a fraction of one in
  // driftd, whose worker polls 4x per step), so two back-to-back requests of 1 + latency steps
  // each must fit one 16-row chunk: latency <= 7.
  std::uniform_int_distribution<int> lat(3, 7);
  WorkerRequest req;
  bool in_flight = false;
  int64_t done_at = 0;
  uint64_t tick = 0;
  std::vector<double> q(3);
  uint64_t seen = 0;
  uint64_t inside = 0;
  for (int64_t k = 0; k < 3000; ++k) {
    for (uint32_t t = 0; t < cfg.rates.ticks_per_step; ++t) {
      exec.tickFromRT(tick, 0, 0);
      exec.noteTimingFromRT(0);
      ++tick;
    }
    core.ingestAdoptions(*seg->telemetry());
    for (uint32_t j = 0; j < 3; ++j)
      q[j] = sim.trueState().position[j];
    scene.update(q, k);
    if (in_flight && k >= done_at) {
      core.complete(req);
      in_flight = false;
    }
    if (!in_flight && core.wantsRequest(k + 1)) {
      core.begin(k + 1, q, req);  // the next step is the first one not yet executed
      ASSERT_EQ(planner.plan(req.input(), scene, req.out), "");
      in_flight = true;
      done_at = k + lat(rng);
    }
    for (const auto& a : rt::readAdoptions(*seg->telemetry(), seen)) {
      seen = a.index;
      if (a.prefix_len > 0 && !a.late && a.seam_pos >= 0) {
        ++inside;
        ASSERT_EQ(a.seam_pos, 0.0f) << "adoption " << a.index;
        if (a.step + 1 < a.start_step + a.prefix_len) {
          ASSERT_EQ(a.seam_slope, 0.0f) << "adoption " << a.index;
        }
      }
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg);
  EXPECT_GE(s.adopted, 300U);
  EXPECT_GE(inside, 250U);
  EXPECT_EQ(s.underruns, 0U);
  EXPECT_EQ(s.faults, 0U);
  EXPECT_EQ(s.seams_inside_nonzero, 0U);
  EXPECT_GE(s.seams_inside_prefix, 250U);
  EXPECT_GE(scene.goalsReached(), 3U);  // the scripted policy does reach its goals
  EXPECT_GE(core.stats().d_est.load(), 3U);
  EXPECT_LE(core.stats().d_est.load(), 9U);
}

// late_chunk: reject with a heavy-tailed inference latency: chunks arrive past their committed
// prefix and are refused while the old chunk lasts (or run later, when it ends). The committed
// prefix of every request is what the executor will run: each published chunk's prefix rows
// are bit-identical to the rows the executor ran at those steps before adopting it, and no
// adoption inside a committed prefix has a seam.
TEST(ClosedLoop, LateRejectPrefixIsWhatRuns) {
  config::Config cfg = test::smallConfig();
  cfg.queue.horizon = 16;
  cfg.executor.late_chunk = config::LateChunkPolicy::kReject;
  rt::SegmentSpec spec;
  spec.horizon = 16;
  spec.dims = 3;
  spec.joints = 3;
  spec.capacity = 4;
  auto seg = rt::ShmSegment::createAnonymous(spec);
  ASSERT_TRUE(seg.ok());
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  ASSERT_TRUE(sim.configure().ok());
  ASSERT_TRUE(sim.activate().ok());
  rt::Executor exec(cfg, sim, *seg);
  ASSERT_TRUE(exec.activate().ok());
  auto writer = rt::ChunkWriter::attach(*seg);
  ASSERT_TRUE(writer.ok());
  WorkerConfig wc;
  wc.planner = "scripted";
  wc.scene.goals = {{0.5, -0.5, 0.3}, {-0.4, 0.6, -0.2}, {0.0, 0.0, 0.0}};
  wc.scene.goal_tolerance = 0.05;
  wc.scene.goal_hold_s = 0.1;
  wc.delay.initial_steps = 3;
  wc.delay.method = DelayMethod::kQuantile;  // the median: rare spikes outrun the prefix
  wc.delay.quantile = 0.5;
  wc.trigger_margin = 3;
  ScriptedPlanner planner(wc, 16, 3, scriptedMaxStep(cfg));
  SimScene scene(wc.scene, cfg.rates.action_hz);
  WorkerCore core(wc, 16, 3, *writer, true);
  std::mt19937_64 rng(5);
  // Heavy tail: log-normal, median 3 steps, sigma 0.9, capped at 14 (one chunk is 16 rows).
  std::lognormal_distribution<double> lat(std::log(3.0), 0.9);
  WorkerRequest req;
  bool in_flight = false;
  int64_t done_at = 0;
  uint64_t tick = 0;
  std::vector<double> q(3);
  std::map<int64_t, std::array<float, 3>> ran;  // step -> row the executor ran
  struct Check {
    uint64_t seq;
    int64_t k0;
    uint32_t len;
    std::vector<float> prefix;
  };
  std::vector<Check> published;
  std::map<uint64_t, int64_t> adopted_at;
  uint64_t seen = 0;
  const rt::SegmentHeader* h = seg->header();
  for (int64_t k = 0; k < 4000; ++k) {
    for (uint32_t t = 0; t < cfg.rates.ticks_per_step; ++t) {
      exec.tickFromRT(tick, 0, 0);
      exec.noteTimingFromRT(0);
      ++tick;
    }
    const uint64_t cur = seg->telemetry()->current_seq.load();
    const uint32_t slot = h->hazard[0].load();
    if (cur != 0 && slot != rt::kNoSlot && seg->slot(slot)->seq == cur) {
      const int64_t i = k - seg->slot(slot)->start_step;
      std::array<float, 3> row{};
      std::memcpy(row.data(), seg->slotRows(slot) + i * 3, sizeof row);
      ran[k] = row;
    }
    for (const auto& a : rt::readAdoptions(*seg->telemetry(), seen)) {
      seen = a.index;
      adopted_at[a.seq] = a.step;
    }
    core.ingestAdoptions(*seg->telemetry());
    for (uint32_t j = 0; j < 3; ++j)
      q[j] = sim.trueState().position[j];
    scene.update(q, k);
    if (in_flight && k >= done_at) {
      if (core.complete(req).published && req.prefix_len > 0) {
        published.push_back({core.lastPublishedSeq(), req.k0, req.prefix_len, req.prefix});
      }
      in_flight = false;
    }
    if (!in_flight && core.wantsRequest(k + 1)) {
      core.begin(k + 1, q, req);
      ASSERT_EQ(planner.plan(req.input(), scene, req.out), "");
      in_flight = true;
      done_at = k + std::clamp<int64_t>(std::llround(lat(rng)), 1, 14);
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg);
  EXPECT_GE(s.late_rejected, 10U) << "the latency never outran a prefix: nothing was tested";
  EXPECT_GE(s.adopted, 200U);
  EXPECT_EQ(s.seams_inside_nonzero, 0U);
  EXPECT_GE(s.seams_inside_prefix, 100U);
  size_t compared = 0;
  for (const Check& c : published) {
    const auto it = adopted_at.find(c.seq);
    const int64_t until =
        it == adopted_at.end() ? c.k0 + c.len : std::min<int64_t>(it->second, c.k0 + c.len);
    for (int64_t st = c.k0; st < until; ++st) {
      const auto r = ran.find(st);
      if (r == ran.end()) continue;  // nothing ran (should not happen here)
      ASSERT_EQ(std::memcmp(r->second.data(), &c.prefix[static_cast<size_t>(st - c.k0) * 3], 12), 0)
          << "chunk seq " << c.seq << " committed a row at step " << st << " that did not run";
      ++compared;
    }
  }
  EXPECT_GE(compared, 500U);
}

}  // namespace
}  // namespace drift::policy
