#include "policy/worker/inference_worker.hpp"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "base/clock.hpp"

namespace drift::policy {

using base::monotonicNs;

namespace {

// The worker thread's side of FailureBackoff: counts, logs (rate-limited) and waits.
class Failures {
 public:
  explicit Failures(uint32_t base_us) : b_(base_us) {}
  void fail(int64_t k, const char* what, const std::string& why, WorkerCore& core) {
    const uint32_t wait_us = b_.fail();
    if (b_.logThisOne()) {
      std::fprintf(stderr,
                   "driftd: %s at step %lld failed: %s (%llu in a row; next attempt in %u ms)\n",
                   what, static_cast<long long>(k), why.c_str(),
                   static_cast<unsigned long long>(b_.consecutive()), wait_us / 1000);
    }
    if (b_.consecutive() > 1) core.noteBackoff();
    usleep(wait_us);
  }
  void succeed() { b_.succeed(); }

 private:
  FailureBackoff b_;
};

}  // namespace

double LatencyInjector::sampleSteps() {
  switch (l_.mode) {
    case LatencyMode::kNone:
      return 0.0;
    case LatencyMode::kFixed:
      return l_.steps;
    case LatencyMode::kUniform:
      return std::uniform_real_distribution<double>(l_.min_steps, l_.max_steps)(rng_);
    case LatencyMode::kLogNormal: {
      const double z = std::normal_distribution<double>(0.0, 1.0)(rng_);
      return std::min(l_.cap_steps, l_.median_steps * std::exp(l_.sigma * z));
    }
    case LatencyMode::kSimSteps:
      return 0.0;  // not a sleep: the lock-step handshake (InferenceWorker::run)
  }
  return 0.0;
}

Result<std::unique_ptr<InferenceWorker>> InferenceWorker::create(const config::Config& cfg,
                                                                 rt::ShmSegment& seg) {
  if (!cfg.policy.builtin) return makeError(cfg.file + ": there is no policy.builtin section");
  WorkerConfig w = *cfg.policy.builtin;
  auto planner = makePlanner(w, cfg);
  if (!planner) return makeError(planner.error());
  auto writer = rt::ChunkWriter::attach(seg);
  if (!writer) return makeError(writer.error());
  return std::unique_ptr<InferenceWorker>(new InferenceWorker(
      cfg, seg, std::move(w), std::move(writer.value()), std::move(planner.value())));
}

InferenceWorker::InferenceWorker(const config::Config& cfg, rt::ShmSegment& seg, WorkerConfig w,
                                 rt::ChunkWriter writer, std::unique_ptr<ChunkPlanner> planner)
    : cfg_(cfg),
      seg_(seg),
      w_(std::move(w)),
      writer_(std::move(writer)),
      planner_(std::move(planner)),
      scene_(w_.scene, cfg.rates.action_hz),
      latency_(w_.latency),
      board_(seg.state()) {
  core_ =
      std::make_unique<WorkerCore>(w_, seg.horizon(), seg.dims(), writer_, planner_->conditioned());
  if (!core_->setTrainedMaxOffset(planner_->maxOffsetSteps()) && planner_->name() != "scripted") {
    std::fprintf(stderr,
                 "driftd: warning: the head's metadata has no max_offset_steps (an export from "
                 "before the field); the delay governor assumes H - 1 = %d "
                 "(policy.builtin.governor.max_offset_steps sets it)\n",
                 core_->maxOffsetSteps());
  }
}

InferenceWorker::~InferenceWorker() {
  stop();
}

Result<void> InferenceWorker::start() {
  if (thread_.joinable()) return makeError("inference worker already started");
  if (w_.latency.lockstep() && lockstep_ == nullptr) {
    return makeError(
        "policy.builtin.inject_latency sim_steps needs the RT loop's lock-step handshake");
  }
  if (w_.features.kind != FeatureSourceKind::kSim && features_ == nullptr) {
    return makeError(std::string("policy.features.source '") + toString(w_.features.kind) +
                     "' needs the daemon's feature provider (the vision boards, or the MuJoCo "
                     "HAL's ground truth)");
  }
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  return {};
}

void InferenceWorker::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  // The safe stop needs ticks: the loop must not wait for a worker that is gone.
  if (lockstep_ != nullptr) lockstep_->release();
}

nlohmann::ordered_json InferenceWorker::statsJson() const {
  const WorkerStats& s = core_->stats();
  constexpr auto r = std::memory_order_relaxed;
  nlohmann::ordered_json o;
  o["planner"] = planner_->name();
  o["strategy"] = toString(w_.strategy);
  o["requests"] = s.requests.load(r);
  o["published"] = s.published.load(r);
  o["publish_rejected"] = s.publish_rejected.load(r);
  o["discarded_epoch"] = s.discarded_epoch.load(r);
  o["zero_prefix"] = s.zero_prefix.load(r);
  o["prefix_short"] = s.prefix_short.load(r);
  o["prefix_mismatch"] = s.prefix_mismatch.load(r);
  o["plan_errors"] = s.plan_errors.load(r);
  o["nonfinite_input"] = s.nonfinite_input.load(r);
  o["backoffs"] = s.backoffs.load(r);
  o["adoptions_seen"] = s.adoptions_seen.load(r);
  o["d_est"] = s.d_est.load(r);
  o["last_prefix_len"] = s.last_prefix_len.load(r);
  o["governor"] = {{"on_excess", toString(w_.governor.on_excess)},
                   {"max_offset_steps", s.max_offset_steps.load(r)},
                   {"episodes", s.governor_episodes.load(r)},
                   {"hold", s.governor_hold.load(r)},
                   {"slow", s.governor_slow.load(r)},
                   {"sync", s.governor_sync.load(r)},
                   {"delay_triggers", s.governor_delay_triggers.load(r)},
                   {"expiry_triggers", s.governor_expiry_triggers.load(r)},
                   {"last_trigger", rt::governorTriggerName(s.governor_last_trigger.load(r))},
                   {"last_excess_delay_steps", s.governor_last_excess_delay.load(r)},
                   {"engaged", s.governor_engaged.load(r) != 0}};
  o["goals_reached"] = goals_reached_.load(r);
  o["feature_cache_hits"] = cache_hits_.load(r);
  o["features"] = {{"source", toString(w_.features.kind)},
                   {"used", gate_.ok.load(r)},
                   {"skipped_no_features", gate_.no_features.load(r)},
                   {"skipped_stale_frames", gate_.stale_frames.load(r)},
                   {"skipped_stale_features", gate_.stale_features.load(r)},
                   {"skipped_rejected", gate_.rejected.load(r)}};
  if (features_ != nullptr) {
    nlohmann::ordered_json chunks = nlohmann::ordered_json::array();
    for (const Provenance& p : recentChunks()) {
      chunks.push_back({{"chunk_seq", p.chunk_seq},
                        {"k0", p.k0},
                        {"obs_step", p.obs_step},
                        {"feature_seq", p.feature_seq},
                        {"frame_seq0", p.frame_seq0},
                        {"obs_capture_ns", p.obs_capture_ns},
                        {"obs_state_ns", p.obs_state_ns},
                        {"request_ns", p.request_ns},
                        {"publish_ns", p.publish_ns}});
    }
    o["recent_chunks"] = std::move(chunks);
  }
  return o;
}

void InferenceWorker::addToReport(nlohmann::ordered_json& driftd) const {
  driftd["worker"] = statsJson();
}

void InferenceWorker::noteProvenance(const Provenance& p) {
  std::lock_guard<std::mutex> lock(prov_mu_);
  prov_[prov_n_ % prov_.size()] = p;
  ++prov_n_;
}

std::vector<InferenceWorker::Provenance> InferenceWorker::recentChunks() const {
  std::lock_guard<std::mutex> lock(prov_mu_);
  std::vector<Provenance> out;
  const uint64_t n = std::min<uint64_t>(prov_n_, prov_.size());
  for (uint64_t i = prov_n_ - n; i < prov_n_; ++i)
    out.push_back(prov_[i % prov_.size()]);
  return out;
}

void InferenceWorker::run() {
  pthread_setname_np(pthread_self(), "drift-infer");
  if (w_.priority > 0) {
    sched_param sp{};
    sp.sched_priority = w_.priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "driftd: warning: inference worker cannot get SCHED_FIFO %d\n",
                   w_.priority);
    }
  }
  if (!w_.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : w_.cpus)
      CPU_SET(c, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) {
      std::fprintf(stderr,
                   "driftd: warning: cannot pin the inference worker to policy.builtin.cpus\n");
    }
  }
  const double step_s = 1.0 / cfg_.rates.action_hz;
  const auto idle_us = static_cast<useconds_t>(std::max(200.0, step_s * 0.25e6));
  WorkerRequest req;
  Failures failures(idle_us);
  std::vector<double> q(seg_.dims());
  rt::StateSnapshot snap;
  FeatureView view;
  int64_t request_ns = 0;
  // Features, begin, plan at step k; false (counted, logged) if no request was made.
  auto request = [&](int64_t k) {
    view = FeatureView{};
    request_ns = 0;
    if (features_ != nullptr) {
      request_ns = monotonicNs();
      const FeatureGate g = features_->acquire(request_ns, view);
      gate_.count(g);
      if (g != FeatureGate::kOk) return false;  // no request on stale or missing observations
    }
    core_->begin(k, q, req);
    PlanInput in = req.input();
    if (features_ != nullptr) {
      req.obs_step = view.obs_step;
      in.features = &view;
    }
    const std::string err = planner_->plan(in, scene_, req.out);
    cache_hits_.store(planner_->cacheHits(), std::memory_order_relaxed);
    if (!err.empty()) {
      core_->notePlanError(planner_->lastErrorNonFinite());
      failures.fail(k, "inference request", err, *core_);
      return false;
    }
    return true;
  };
  // Publishes the planned request and logs the governor's edges.
  auto publish = [&](int64_t k) {
    const CompleteResult cr = core_->complete(req);
    if (cr.excess_began && (cr.trigger & rt::kGovernorTriggerDelay) != 0) {
      std::fprintf(stderr,
                   "driftd: warning: delay %lld steps exceeds the head's trained maximum offset "
                   "%d: governor '%s' engaged\n",
                   static_cast<long long>(cr.delay_steps), core_->maxOffsetSteps(),
                   toString(w_.governor.on_excess));
    } else if (cr.excess_began) {
      std::fprintf(stderr,
                   "driftd: warning: the chunk planned at step %lld arrived after %lld steps but "
                   "the running chunk had %lld rows left: its committed prefix expired; governor "
                   "'%s' engaged\n",
                   static_cast<long long>(req.k0), static_cast<long long>(cr.delay_steps),
                   static_cast<long long>(cr.rows_left), toString(w_.governor.on_excess));
    } else if (cr.excess_ended) {
      std::fprintf(stderr,
                   "driftd: delay back to %lld steps (<= %d, in time for the running chunk): "
                   "governor released\n",
                   static_cast<long long>(cr.delay_steps), core_->maxOffsetSteps());
    }
    if (cr.published || (cr.governed && !cr.discarded)) {
      failures.succeed();
    } else if (!cr.discarded) {
      failures.fail(k, "publish", rt::toString(cr.reason), *core_);
    }
    if (features_ != nullptr && cr.published) {
      noteProvenance({core_->lastPublishedSeq(), req.k0, view.obs_step, view.feature_seq,
                      view.obs_frame_seq0, view.obs_capture_ns, view.obs_state_ns, request_ns,
                      monotonicNs()});
    }
  };
  if (lockstep_ != nullptr) {
    // Exact delay in simulated steps: the loop stands after the first tick of a step the
    // worker has not acknowledged, so the observation, the request and the publication happen
    // at known steps. The worker acknowledges up to the step before the next one it must see
    // (a request may be wanted, or the one in flight is due), so the loop waits only there.
    const auto d = static_cast<int64_t>(w_.latency.lockstepSteps());
    const timespec slice{0, 20'000};
    int64_t acked = -1;
    int64_t due = -1;  // the step the request in flight is published at (-1: none)
    while (!stop_.load(std::memory_order_acquire)) {
      writer_.heartbeat();
      const int64_t k = lockstep_->arrived();
      if (k <= acked) {
        clock_nanosleep(CLOCK_MONOTONIC, 0, &slice, nullptr);
        continue;
      }
      core_->ingestAdoptions(*seg_.telemetry());
      if (board_.read(snap)) {
        for (uint32_t j = 0; j < seg_.dims(); ++j)
          q[j] = snap.state.position[j];
        if (scene_.update(q, k)) goals_reached_.fetch_add(1, std::memory_order_relaxed);
        if (due >= 0 && k >= due) {
          publish(k);
          due = -1;
        }
        if (due < 0 && core_->wantsRequest(k) && request(k)) {
          due = k + d;
          if (d == 0) {
            publish(k);  // adopted at the step it observed
            due = -1;
          }
        }
      }
      const int64_t next =
          due >= 0 ? std::min(due, core_->nextRequestStep(k)) : core_->nextRequestStep(k);
      acked = next - 1;
      lockstep_->ack(acked);
    }
    return;
  }
  while (!stop_.load(std::memory_order_acquire)) {
    writer_.heartbeat();
    core_->ingestAdoptions(*seg_.telemetry());
    if (!board_.read(snap)) {
      usleep(idle_us);
      continue;
    }
    for (uint32_t j = 0; j < seg_.dims(); ++j)
      q[j] = snap.state.position[j];
    const int64_t k = writer_.currentStep();
    if (scene_.update(q, k)) goals_reached_.fetch_add(1, std::memory_order_relaxed);
    if (!core_->wantsRequest(k) || !request(k)) {
      usleep(idle_us);
      continue;
    }
    const double extra = latency_.sampleSteps();
    if (extra > 0) usleep(static_cast<useconds_t>(extra * step_s * 1e6));
    publish(k);
  }
}

}  // namespace drift::policy
