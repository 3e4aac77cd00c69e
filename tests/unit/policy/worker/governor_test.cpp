// The delay governor in a closed loop in simulated time (executor + simulated robot + worker +
// scripted planner): the injected inference latency jumps above the trained maximum offset and
// back. Each fallback (hold, slow, sync) engages while the delay is in excess — counted, and
// visible in what is published — and disengages when it returns.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "hal/sim/sim_robot.hpp"
#include "policy/worker/worker_core.hpp"
#include "rt/executor.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/test_config.hpp"

namespace drift::policy {
namespace {

constexpr uint32_t kH = 16;
constexpr uint32_t kD = 3;
constexpr int kTrainedMax = 6;
// Latency (steps from request to completion): 3, then 10 over [kExcessFrom, kExcessTo), then 3.
constexpr int64_t kExcessFrom = 600;
constexpr int64_t kExcessTo = 1400;
constexpr int64_t kSteps = 2200;

int latencyAt(int64_t k) {
  return k >= kExcessFrom && k < kExcessTo ? 10 : 3;
}

struct Published {
  int64_t k0 = 0;  // request step
  CompleteResult cr;
  rt::ChunkMeta meta;       // as read back from the slot
  std::vector<float> out;   // what the planner produced
  std::vector<float> rows;  // what was published
};

struct LoopResult {
  std::vector<Published> completions;
  uint64_t engaged_at_excess_end = 0;
  uint64_t engaged_at_end = 0;
  uint64_t hold = 0, slow = 0, sync = 0, episodes = 0;
  uint64_t counters_before_excess = 0;
  uint64_t counters_after_settle = 0;  // hold + slow + sync at kExcessTo + 100
  rt::TelemetrySnapshot tel;
};

LoopResult runLoop(config::GovernorPolicy policy) {
  LoopResult out;
  config::Config cfg = test::smallConfig();
  cfg.queue.horizon = kH;
  rt::SegmentSpec spec;
  spec.horizon = kH;
  spec.dims = kD;
  spec.joints = kD;
  spec.capacity = 4;
  auto seg = rt::ShmSegment::createAnonymous(spec);
  EXPECT_TRUE(seg.ok());
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  EXPECT_TRUE(sim.configure().ok());
  EXPECT_TRUE(sim.activate().ok());
  rt::Executor exec(cfg, sim, *seg);
  EXPECT_TRUE(exec.activate().ok());
  auto writer = rt::ChunkWriter::attach(*seg);
  EXPECT_TRUE(writer.ok());
  WorkerConfig wc;
  wc.planner = "scripted";
  wc.scene.goals = {{0.5, -0.5, 0.3}, {-0.4, 0.6, -0.2}, {0.0, 0.0, 0.0}};
  wc.scene.goal_tolerance = 0.05;
  wc.scene.goal_hold_s = 0.1;
  wc.delay.initial_steps = 4;
  wc.governor.on_excess = policy;
  ScriptedPlanner planner(wc, kH, kD, scriptedMaxStep(cfg));
  SimScene scene(wc.scene, cfg.rates.action_hz);
  WorkerCore core(wc, kH, kD, *writer, true);
  EXPECT_TRUE(core.setTrainedMaxOffset(kTrainedMax));  // as the head's metadata states it
  EXPECT_EQ(core.maxOffsetSteps(), kTrainedMax);
  const WorkerStats& st = core.stats();
  const auto fallbacks = [&] {
    return st.governor_hold.load() + st.governor_slow.load() + st.governor_sync.load();
  };
  WorkerRequest req;
  bool in_flight = false;
  int64_t done_at = 0;
  uint64_t tick = 0;
  std::vector<double> q(kD);
  for (int64_t k = 0; k < kSteps; ++k) {
    for (uint32_t t = 0; t < cfg.rates.ticks_per_step; ++t) {
      exec.tickFromRT(tick, 0, 0);
      exec.noteTimingFromRT(0);
      ++tick;
    }
    core.ingestAdoptions(*seg->telemetry());
    for (uint32_t j = 0; j < kD; ++j)
      q[j] = sim.trueState().position[j];
    scene.update(q, k);
    if (in_flight && k >= done_at) {
      Published p;
      p.k0 = req.k0;
      p.out = req.out;
      const uint64_t before = core.lastPublishedSeq();
      p.cr = core.complete(req);
      if (p.cr.published) {
        EXPECT_NE(core.lastPublishedSeq(), before);
        const uint64_t l = seg->header()->latest.load();
        const auto slot = static_cast<uint32_t>(l & 0xFFU);
        const rt::SlotHeader* s = seg->slot(slot);
        p.meta.start_step = s->start_step;
        p.meta.prefix_len = s->prefix_len;
        p.meta.exec_offset = s->exec_offset;
        const float* r = seg->slotRows(slot);
        p.rows.assign(r, r + static_cast<size_t>(s->rows) * kD);
      }
      out.completions.push_back(std::move(p));
      in_flight = false;
    }
    if (!in_flight && core.wantsRequest(k + 1)) {
      core.begin(k + 1, q, req);
      EXPECT_EQ(planner.plan(req.input(), scene, req.out), "");
      in_flight = true;
      done_at = k + latencyAt(k);
    }
    if (k == kExcessFrom - 1) out.counters_before_excess = fallbacks();
    if (k == kExcessTo - 1) out.engaged_at_excess_end = st.governor_engaged.load();
    if (k == kExcessTo + 100) out.counters_after_settle = fallbacks();
  }
  out.engaged_at_end = st.governor_engaged.load();
  out.hold = st.governor_hold.load();
  out.slow = st.governor_slow.load();
  out.sync = st.governor_sync.load();
  out.episodes = st.governor_episodes.load();
  out.tel = rt::snapshotTelemetry(*seg);
  return out;
}

// Completions whose request was made inside the excess window with the full latency.
bool inExcess(const Published& p) {
  return p.k0 > kExcessFrom + 1 && p.k0 + 10 < kExcessTo;
}
bool settled(const Published& p) {
  return p.k0 > kExcessTo + 100;
}

void expectEngagesAndDisengages(const LoopResult& r, uint64_t fallbacks) {
  EXPECT_EQ(r.counters_before_excess, 0U);  // delay 2 <= 6: never engaged
  EXPECT_GT(fallbacks, 10U);
  EXPECT_EQ(r.episodes, 1U);  // one episode of excess, logged once
  EXPECT_EQ(r.engaged_at_excess_end, 1U);
  EXPECT_EQ(r.engaged_at_end, 0U);
  EXPECT_EQ(r.hold + r.slow + r.sync, fallbacks);  // only the configured one
  EXPECT_EQ(r.counters_after_settle, fallbacks);   // nothing after the delay fell
  EXPECT_EQ(r.tel.faults, 0U);
  size_t settled_published = 0;
  for (const Published& p : r.completions) {
    if (!settled(p)) continue;
    EXPECT_FALSE(p.cr.governed) << "k0 " << p.k0;
    settled_published += p.cr.published ? 1 : 0;
  }
  EXPECT_GT(settled_published, 50U);  // asynchronous prefix-copy planning is back
}

TEST(Governor, HoldPublishesNothingWhileTheDelayExceedsTheTrainedMaximum) {
  const LoopResult r = runLoop(config::GovernorPolicy::kHold);
  expectEngagesAndDisengages(r, r.hold);
  size_t held = 0;
  for (const Published& p : r.completions) {
    if (!inExcess(p)) continue;
    EXPECT_FALSE(p.cr.published) << "k0 " << p.k0;
    EXPECT_TRUE(p.cr.governed);
    EXPECT_EQ(p.cr.delay_steps, 9);
    ++held;
  }
  EXPECT_GT(held, 10U);
  EXPECT_GT(r.tel.underruns, 0U);  // the executor held at the end of the committed chunk
}

TEST(Governor, SlowStretchesThePublishedSuffix) {
  const LoopResult r = runLoop(config::GovernorPolicy::kSlow);
  expectEngagesAndDisengages(r, r.slow);
  size_t stretched = 0;
  for (const Published& p : r.completions) {
    if (!inExcess(p) || !p.cr.published) continue;
    ASSERT_TRUE(p.cr.governed);
    ASSERT_EQ(p.cr.delay_steps, 9);  // stretch 9 / 6 = 1.5: row L + 3 is planned row L + 2
    const uint32_t L = p.meta.prefix_len;
    if (L + 3 >= kH) continue;
    for (uint32_t j = 0; j < kD; ++j) {
      EXPECT_EQ(p.rows[(L + 3) * kD + j], p.out[(L + 2) * kD + j]) << "k0 " << p.k0;
      EXPECT_EQ(p.rows[L * kD + j], p.out[L * kD + j]);
    }
    ++stretched;
  }
  EXPECT_GT(stretched, 10U);
}

TEST(Governor, SyncPlansAtTheEndOfTheRunningChunkWithOffsetZero) {
  const LoopResult r = runLoop(config::GovernorPolicy::kSync);
  expectEngagesAndDisengages(r, r.sync);
  size_t synced = 0;
  for (const Published& p : r.completions) {
    if (!inExcess(p) || !p.cr.published) continue;
    EXPECT_TRUE(p.cr.governed);
    EXPECT_EQ(p.meta.prefix_len, 0U);
    EXPECT_EQ(p.meta.exec_offset, 0U);
    EXPECT_GT(p.meta.start_step, p.k0);  // starts where it arrives, not where it was planned
    ++synced;
  }
  EXPECT_GT(synced, 10U);
}

}  // namespace
}  // namespace drift::policy
