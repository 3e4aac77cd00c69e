// The delay governor in a closed loop in simulated time (executor + simulated robot + worker +
// scripted planner): the injected inference latency jumps above the trained maximum offset and
// back. Each fallback (hold, slow, sync) engages while the delay is in excess — counted, and
// visible in what is published — and disengages when it returns. A latency step that stays
// below the trained maximum but outruns the rows the running chunk has left engages it too
// (the committed prefix expires). The counters are read back from the shm telemetry block.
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
constexpr double kSlowMax = config::GovernorConfig{}.slow_max_factor;
// Latency (steps from request to completion): 3, then 10 over [kExcessFrom, kExcessTo), then 3.
constexpr int64_t kExcessFrom = 600;
constexpr int64_t kExcessTo = 1400;
constexpr int64_t kSteps = 2200;

struct Injection {
  int trained_max = kTrainedMax;
  int high_latency = 10;  // steps, over [kExcessFrom, kExcessTo); 3 outside
  int latencyAt(int64_t k) const { return k >= kExcessFrom && k < kExcessTo ? high_latency : 3; }
};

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
  uint64_t hold = 0, slow = 0, sync = 0, episodes = 0, delay_triggers = 0, expiry_triggers = 0;
  uint64_t counters_before_excess = 0;
  uint64_t counters_after_settle = 0;  // hold + slow + sync at kExcessTo + 100
  rt::TelemetrySnapshot tel;
};

LoopResult runLoop(config::GovernorPolicy policy, Injection inj = {}) {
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
  EXPECT_TRUE(core.setTrainedMaxOffset(inj.trained_max));  // as the head's metadata states it
  EXPECT_EQ(core.maxOffsetSteps(), inj.trained_max);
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
      done_at = k + inj.latencyAt(k);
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
  out.delay_triggers = st.governor_delay_triggers.load();
  out.expiry_triggers = st.governor_expiry_triggers.load();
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

// What another reader of the segment sees equals the worker's own counters.
void expectShmMatches(const LoopResult& r, config::GovernorPolicy policy) {
  const rt::GovernorSnapshot& g = r.tel.governor;
  EXPECT_TRUE(g.configured);
  EXPECT_EQ(static_cast<uint32_t>(g.on_excess), static_cast<uint32_t>(policy) + 1);
  EXPECT_EQ(g.mode, rt::GovernorMode::kReleased);  // released at the end
  EXPECT_EQ(g.hold, r.hold);
  EXPECT_EQ(g.slow, r.slow);
  EXPECT_EQ(g.sync, r.sync);
  EXPECT_EQ(g.episodes, r.episodes);
  EXPECT_EQ(g.delay_triggers, r.delay_triggers);
  EXPECT_EQ(g.expiry_triggers, r.expiry_triggers);
}

// Stretch 9 / 6 = 1.5 for the delay, more where the running chunk had fewer rows left than
// the delay (prefix expiry), capped by slow_max_factor (4 by default): row L + i is the planned
// motion at L + i / factor, linear between planned rows, computed as the worker does.
void expectStretched(const Published& p) {
  const double f = p.cr.stretch;
  double want = 9.0 / kTrainedMax;
  if (p.cr.rows_left >= 0)
    want = std::max(want, 9.0 / std::max(1.0, static_cast<double>(p.cr.rows_left)));
  if (p.cr.rows_left == 0) want = 9.0;  // the running chunk had ended: the cap
  EXPECT_EQ(f, std::clamp(want, 1.0, kSlowMax)) << "k0 " << p.k0;
  const uint32_t L = p.meta.prefix_len;
  for (uint32_t i = L; i < kH; ++i) {
    const double src = L + (i - L) / f;
    const auto a = std::min(static_cast<uint32_t>(src), kH - 1);
    const uint32_t b = std::min(a + 1, kH - 1);
    const double t = src - a;
    for (uint32_t j = 0; j < kD; ++j) {
      const double va = p.out[a * kD + j];
      const double vb = p.out[b * kD + j];
      EXPECT_EQ(p.rows[i * kD + j], static_cast<float>(va + t * (vb - va))) << "k0 " << p.k0;
    }
  }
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
  expectShmMatches(r, config::GovernorPolicy::kHold);
  EXPECT_GT(r.delay_triggers, 10U);
  EXPECT_EQ(r.tel.governor.max_offset_steps, static_cast<uint32_t>(kTrainedMax));
  EXPECT_EQ(r.tel.governor.last_excess_delay, 9);  // latency 10 from the step after k0
  EXPECT_NE(r.tel.governor.last_trigger & rt::kGovernorTriggerDelay, 0U);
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
  expectShmMatches(r, config::GovernorPolicy::kSlow);
  size_t stretched = 0;
  for (const Published& p : r.completions) {
    if (!inExcess(p) || !p.cr.published) continue;
    ASSERT_TRUE(p.cr.governed);
    ASSERT_EQ(p.cr.delay_steps, 9);
    expectStretched(p);
    ++stretched;
  }
  EXPECT_GT(stretched, 10U);
}

TEST(Governor, SyncPlansAtTheEndOfTheRunningChunkWithOffsetZero) {
  const LoopResult r = runLoop(config::GovernorPolicy::kSync);
  expectEngagesAndDisengages(r, r.sync);
  expectShmMatches(r, config::GovernorPolicy::kSync);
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

// Latency 3 -> 7 steps with a trained maximum of 14: the delay never exceeds the maximum, but
// the first requests after the step were triggered for a delay of ~2 and arrive after the
// running chunk ran out. (16 rows sustain a delay of 6; at 9 every chunk would expire.) The
// governor engages for those (prefix expiry, not delay), then the delay estimate catches up,
// requests start earlier and it releases.
LoopResult runExpiry(config::GovernorPolicy policy) {
  return runLoop(policy, Injection{.trained_max = 14, .high_latency = 7});
}

// `sync`: each trigger is followed by the one chunk planned in sync (governed, trigger 0).
void expectExpiryOnly(const LoopResult& r, uint64_t fallbacks, bool sync = false) {
  EXPECT_EQ(r.counters_before_excess, 0U);
  EXPECT_EQ(r.delay_triggers, 0U);  // 6 <= 14 throughout
  EXPECT_GE(r.expiry_triggers, 1U);
  // Every governed chunk was an expiry (and, with sync, the synchronous chunk after it).
  EXPECT_EQ(fallbacks, (sync ? 2 : 1) * r.expiry_triggers);
  EXPECT_GE(r.episodes, 1U);
  EXPECT_EQ(r.engaged_at_end, 0U);
  EXPECT_EQ(r.tel.governor.last_trigger, rt::kGovernorTriggerExpiry);
  EXPECT_EQ(r.tel.governor.last_excess_delay, 6);
  EXPECT_GE(r.tel.governor.last_excess_step, kExcessFrom);
  EXPECT_LT(r.tel.governor.last_excess_step, kExcessTo);
  size_t expired = 0;
  for (const Published& p : r.completions) {
    if (p.cr.trigger == 0) {
      if (p.cr.governed) {  // the synchronous chunk: planned from the held state, offset 0
        EXPECT_TRUE(sync) << "k0 " << p.k0;
        EXPECT_TRUE(p.cr.published);
        EXPECT_EQ(p.meta.prefix_len, 0U);
      }
      continue;
    }
    EXPECT_EQ(p.cr.trigger, rt::kGovernorTriggerExpiry) << "k0 " << p.k0;
    EXPECT_TRUE(p.cr.governed);
    EXPECT_GE(p.cr.rows_left, 0);
    EXPECT_GE(p.cr.delay_steps, p.cr.rows_left) << "k0 " << p.k0;  // it arrived too late
    ++expired;
  }
  EXPECT_EQ(expired, r.expiry_triggers);
  // Well after the step, with the latency still high, requests are in time again.
  for (const Published& p : r.completions) {
    if (p.k0 > kExcessFrom + 100) {
      EXPECT_EQ(p.cr.trigger, 0U) << "k0 " << p.k0;
    }
  }
}

TEST(Governor, HoldEngagesWhenThePrefixWouldExpireBelowTheTrainedMaximum) {
  const LoopResult r = runExpiry(config::GovernorPolicy::kHold);
  expectExpiryOnly(r, r.hold);
  expectShmMatches(r, config::GovernorPolicy::kHold);
  EXPECT_EQ(r.slow + r.sync, 0U);
  for (const Published& p : r.completions) {
    if (p.cr.trigger != 0) {
      EXPECT_FALSE(p.cr.published) << "k0 " << p.k0;
    }
  }
}

TEST(Governor, SlowStretchesByTheRowsThatWereLeftWhenThePrefixExpires) {
  const LoopResult r = runExpiry(config::GovernorPolicy::kSlow);
  expectExpiryOnly(r, r.slow);
  expectShmMatches(r, config::GovernorPolicy::kSlow);
  EXPECT_EQ(r.hold + r.sync, 0U);
  size_t stretched = 0;
  for (const Published& p : r.completions) {
    if (p.cr.trigger == 0 || !p.cr.published) continue;
    // The delay (6) is within the trained maximum: the factor is delay / rows left alone.
    EXPECT_GT(p.cr.stretch, 1.0);
    EXPECT_EQ(p.cr.stretch, std::clamp(static_cast<double>(p.cr.delay_steps) /
                                           std::max(1.0, static_cast<double>(p.cr.rows_left)),
                                       1.0, kSlowMax));
    ++stretched;
  }
  EXPECT_GE(stretched, 1U);
}

TEST(Governor, SyncEngagesWhenThePrefixWouldExpire) {
  const LoopResult r = runExpiry(config::GovernorPolicy::kSync);
  expectExpiryOnly(r, r.sync, true);
  expectShmMatches(r, config::GovernorPolicy::kSync);
  EXPECT_EQ(r.hold + r.slow, 0U);
}

}  // namespace
}  // namespace drift::policy
