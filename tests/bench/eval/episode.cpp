#include "tests/bench/eval/episode.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <random>

#include "hal/sim/sim_robot.hpp"
#include "policy/worker/inference_worker.hpp"
#include "policy/worker/planner.hpp"
#include "policy/worker/sim_scene.hpp"
#include "policy/worker/worker_core.hpp"
#include "rt/executor.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"
#include "tests/bench/eval/metrics.hpp"

namespace drift::eval {

namespace {

// The injected latency in whole action steps: the sample rounded to the nearest step, at least
// one (a request begun before step k0 cannot be executed at k0).
int64_t sampleLatency(policy::LatencyInjector& inj) {
  return std::max<int64_t>(1, std::llround(inj.sampleSteps()));
}

// Executor + simulated robot + shm segment + the writer lease of one episode. Not movable: the
// executor keeps references to the config and the segment.
class Rig {
 public:
  Rig(const config::Config& base, const EpisodeSpec& spec) : cfg_(base) {
    if (spec.horizon > 0) cfg_.queue.horizon = spec.horizon;
    cfg_.hal.sim.seed = base.hal.sim.seed + spec.seed * 7919;
  }
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  std::string setup() {
    auto seg = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg_));
    if (!seg) return seg.error();
    seg_.emplace(std::move(seg.value()));
    sim_ = std::make_unique<hal::SimRobot>(cfg_.robot, cfg_.hal.sim, cfg_.rates.motorHz());
    if (auto r = sim_->configure(); !r) return r.error();
    if (auto r = sim_->activate(); !r) return r.error();
    exec_ = std::make_unique<rt::Executor>(cfg_, *sim_, *seg_);
    if (auto r = exec_->activate(); !r) return r.error();
    auto w = rt::ChunkWriter::attach(*seg_);
    if (!w) return w.error();
    writer_.emplace(std::move(w.value()));
    board_.emplace(seg_->state());
    return {};
  }

  // Runs the r ticks of one action step and appends them to the trace.
  void runStep(EpisodeResult& out, double& err_sq, uint64_t& err_n) {
    const uint32_t d = seg_->dims();
    for (uint32_t t = 0; t < cfg_.rates.ticks_per_step; ++t) {
      exec_->tickFromRT(tick_, 0, 0);
      exec_->noteTimingFromRT(0);
      ++tick_;
      const hal::Command& c = exec_->lastCommand();
      const hal::RobotState& truth = sim_->trueState();
      double err = 0.0;
      for (uint32_t j = 0; j < d; ++j) {
        out.cmd.push_back(c.position[j]);
        err = std::max(err, std::abs(c.position[j] - truth.position[j]));
      }
      out.tick_seq.push_back(seg_->telemetry()->current_seq.load(std::memory_order_relaxed));
      err_sq += err * err;
      ++err_n;
      out.tracking_max = std::max(out.tracking_max, err);
    }
  }

  // Copies the chunk just published (the latest slot) into the episode's record.
  void captureLatest(EpisodeResult& out) const {
    const uint64_t latest = seg_->header()->latest.load(std::memory_order_seq_cst);
    if (latest == 0) return;
    const auto slot = static_cast<uint32_t>(latest & 0xFF);
    const rt::SlotHeader& h = *seg_->slot(slot);
    EpisodeResult::Chunk ch;
    ch.seq = h.seq;
    ch.start = h.start_step;
    ch.rows = h.rows;
    const float* rows = seg_->slotRows(slot);
    ch.data.assign(rows, rows + static_cast<size_t>(h.rows) * seg_->dims());
    if (out.chunks.empty() || out.chunks.back().seq < ch.seq) out.chunks.push_back(std::move(ch));
  }

  bool measured(std::vector<double>& q) {
    rt::StateSnapshot snap;
    if (!board_->read(snap)) return false;
    for (size_t j = 0; j < q.size(); ++j)
      q[j] = snap.state.position[j];
    return true;
  }

  const config::Config& cfg() const { return cfg_; }
  rt::ShmSegment& seg() { return *seg_; }
  rt::ChunkWriter& writer() { return *writer_; }

 private:
  config::Config cfg_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<hal::SimRobot> sim_;
  std::unique_ptr<rt::Executor> exec_;
  std::optional<rt::ChunkWriter> writer_;
  std::optional<rt::StateBoard> board_;
  uint64_t tick_ = 0;
};

}  // namespace

std::vector<std::vector<double>> episodeGoals(const config::Config& cfg, uint64_t seed,
                                              uint32_t count) {
  std::mt19937_64 rng(seed * 104729 + 3);
  std::uniform_real_distribution<double> off(-0.6, 0.6);
  const size_t n = cfg.robot.joints.size();
  std::vector<std::vector<double>> goals(count, std::vector<double>(n));
  for (auto& g : goals) {
    for (size_t j = 0; j < n; ++j) {
      const auto& jc = cfg.robot.joints[j];
      const double q0 =
          j < cfg.hal.sim.initial_position.size() ? cfg.hal.sim.initial_position[j] : 0.0;
      const double margin = 0.15 * (jc.position_max - jc.position_min);
      g[j] = std::clamp(q0 + off(rng), jc.position_min + margin, jc.position_max - margin);
    }
  }
  return goals;
}

EpisodeResult runEpisode(const config::Config& base, const policy::WorkerConfig& wbase,
                         const EpisodeSpec& spec) {
  EpisodeResult out;
  Rig rig(base, spec);
  if (std::string e = rig.setup(); !e.empty()) {
    out.error = e;
    return out;
  }
  const config::Config& cfg = rig.cfg();
  const uint32_t h = cfg.queue.horizon;
  const uint32_t d = cfg.queue.dims;
  const double hz = cfg.rates.action_hz;
  out.dims = d;
  out.ticks_per_step = cfg.rates.ticks_per_step;
  out.action_hz = hz;

  policy::WorkerConfig w = wbase;
  w.strategy = spec.strategy;
  w.latency = spec.latency.injection;
  w.latency.seed = spec.latency.injection.seed + spec.seed * 1000003;
  w.planner = spec.planner;
  if (spec.exec_horizon > 0) {
    w.trigger = policy::TriggerMode::kPeriod;
    w.period_steps = spec.exec_horizon;
  } else {
    w.trigger = policy::TriggerMode::kAdaptive;
  }
  if (spec.scene.goals.empty()) {
    w.scene.goals = episodeGoals(cfg, spec.seed, spec.goals);
  } else {
    w.scene = spec.scene;
  }
  out.goals_target = spec.goals;

  auto planner = policy::makePlanner(w, cfg);
  if (!planner) {
    out.error = planner.error();
    return out;
  }
  policy::ChunkPlanner& plan = *planner.value();
  policy::SimScene scene(w.scene, hz);
  policy::WorkerCore core(w, h, d, rig.writer(), plan.conditioned());
  policy::LatencyInjector latency(w.latency);

  const auto max_steps = static_cast<int64_t>(std::llround(spec.max_seconds * hz));
  out.cmd.reserve(static_cast<size_t>(max_steps) * cfg.rates.ticks_per_step * d);
  out.tick_seq.reserve(static_cast<size_t>(max_steps) * cfg.rates.ticks_per_step);
  std::vector<rt::AdoptionEvent> events;
  uint64_t seen = 0;
  std::vector<double> q(d, 0.0);
  double err_sq = 0.0;
  uint64_t err_n = 0;
  int64_t goal_since = 0;
  uint64_t plan_errors = 0;

  policy::WorkerRequest req;                                // asynchronous mode
  std::vector<float> sync_out(static_cast<size_t>(h) * d);  // synchronous mode
  int64_t sync_k0 = 0;
  int64_t sync_end = 0;  // first step the last synchronous chunk no longer covers
  const uint32_t sync_rows = spec.exec_horizon > 0 ? std::min(spec.exec_horizon, h) : h;
  bool in_flight = false;
  int64_t done_at = 0;

  int64_t k = 0;
  for (; k < max_steps; ++k) {
    rig.runStep(out, err_sq, err_n);
    core.ingestAdoptions(*rig.seg().telemetry());
    for (const rt::AdoptionEvent& a : rt::readAdoptions(*rig.seg().telemetry(), seen)) {
      seen = a.index;
      events.push_back(a);
    }
    if (!rig.measured(q)) continue;
    if (scene.update(q, k)) {
      out.time_to_goal_s.push_back(static_cast<double>(k - goal_since) / hz);
      goal_since = k;
      if (scene.goalsReached() >= spec.goals) {
        ++k;
        break;
      }
    }
    if (spec.mode == ReplanMode::kAsync) {
      if (in_flight && k >= done_at) {
        if (core.complete(req).published) rig.captureLatest(out);
        in_flight = false;
      }
      if (!in_flight && core.wantsRequest(k + 1)) {
        core.begin(k + 1, q, req);  // k + 1: the first step not yet executed
        const std::string err = plan.plan(req.input(), scene, req.out);
        if (!err.empty()) {
          core.notePlanError();
          if (plan_errors++ == 0) out.error = "plan: " + err;
          continue;
        }
        in_flight = true;
        done_at = k + sampleLatency(latency);
      }
    } else {
      if (in_flight && k >= done_at) {
        rt::ChunkMeta m;
        m.start_step = k + 1;  // it arrives now: the robot held since sync_k0
        m.obs_step = sync_k0;
        m.source = 100;
        const rt::PublishResult pr = rig.writer().publish(
            m, std::span<const float>(sync_out.data(), sync_rows * d), sync_rows, {});
        if (pr.ok()) {
          rig.captureLatest(out);
          ++out.published;
          sync_end = k + 1 + sync_rows;
        } else {
          ++out.publish_rejected;
        }
        in_flight = false;
      }
      if (!in_flight && k + 1 >= sync_end) {
        // The chunk is used up: observe now and plan without a prefix; the robot holds.
        sync_k0 = k + 1;
        policy::PlanInput in;
        in.k0 = sync_k0;
        in.q = q;
        ++out.requests;
        const std::string err = plan.plan(in, scene, sync_out);
        if (!err.empty()) {
          if (plan_errors++ == 0) out.error = "plan: " + err;
          continue;
        }
        in_flight = true;
        done_at = k + sampleLatency(latency);
      }
    }
  }

  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(rig.seg());
  out.duration_s = static_cast<double>(k) / hz;
  out.underruns = s.underruns;
  out.underrun_ticks = s.underrun_ticks;
  out.late_accepted = s.late_accepted;
  out.late_rejected = s.late_rejected;
  out.adopted = s.adopted;
  out.safety_clamps = s.safety_clamps;
  out.faults = s.faults;
  out.goals_reached = static_cast<uint32_t>(scene.goalsReached());
  out.success = out.goals_reached >= spec.goals;
  out.tracking_rms = err_n > 0 ? std::sqrt(err_sq / static_cast<double>(err_n)) : 0.0;
  if (spec.mode == ReplanMode::kAsync) {
    const policy::WorkerStats& ws = core.stats();
    out.requests = ws.requests.load();
    out.published = ws.published.load();
    out.publish_rejected = ws.publish_rejected.load();
    out.prefix_mismatch = ws.prefix_mismatch.load();
    out.prefix_short = ws.prefix_short.load();
    out.final_d_est = ws.d_est.load();
  }
  for (const rt::AdoptionEvent& a : events)
    out.delays.push_back(a.delay);
  out.hold_s = holdSeconds(out);
  out.adoptions = computeSeams(out, events);
  if (!spec.keep_trace) {
    out.cmd = {};
    out.tick_seq = {};
    out.chunks = {};
  }
  return out;
}

}  // namespace drift::eval
