#include "policy/worker/inference_worker.hpp"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace drift::policy {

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
  }
  return 0.0;
}

Result<std::unique_ptr<InferenceWorker>> InferenceWorker::create(const config::Config& cfg,
                                                                 rt::ShmSegment& seg) {
  auto w = parseWorkerConfig(cfg);
  if (!w) return makeError(w.error());
  auto planner = makePlanner(w.value(), cfg);
  if (!planner) return makeError(planner.error());
  auto writer = rt::ChunkWriter::attach(seg);
  if (!writer) return makeError(writer.error());
  return std::unique_ptr<InferenceWorker>(new InferenceWorker(
      cfg, seg, std::move(w.value()), std::move(writer.value()), std::move(planner.value())));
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
}

InferenceWorker::~InferenceWorker() {
  stop();
}

Result<void> InferenceWorker::start() {
  if (thread_.joinable()) return makeError("inference worker already started");
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  return {};
}

void InferenceWorker::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

std::string InferenceWorker::statsJson() const {
  const WorkerStats& s = core_->stats();
  constexpr auto r = std::memory_order_relaxed;
  std::string o =
      "{\"planner\":\"" + planner_->name() + "\",\"strategy\":\"" + toString(w_.strategy) + "\"";
  auto add = [&o](const char* k, uint64_t v) {
    o += ",\"" + std::string(k) + "\":" + std::to_string(v);
  };
  add("requests", s.requests.load(r));
  add("published", s.published.load(r));
  add("publish_rejected", s.publish_rejected.load(r));
  add("discarded_epoch", s.discarded_epoch.load(r));
  add("zero_prefix", s.zero_prefix.load(r));
  add("prefix_short", s.prefix_short.load(r));
  add("prefix_mismatch", s.prefix_mismatch.load(r));
  add("plan_errors", s.plan_errors.load(r));
  add("adoptions_seen", s.adoptions_seen.load(r));
  add("d_est", s.d_est.load(r));
  add("last_prefix_len", s.last_prefix_len.load(r));
  add("goals_reached", goals_reached_.load(r));
  add("feature_cache_hits", cache_hits_.load(r));
  return o + "}";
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
  std::vector<double> q(seg_.dims());
  rt::StateSnapshot snap;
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
    if (!core_->wantsRequest(k)) {
      usleep(idle_us);
      continue;
    }
    core_->begin(k, q, req);
    const std::string err = planner_->plan(req.input(), scene_, req.out);
    cache_hits_.store(planner_->cacheHits(), std::memory_order_relaxed);
    if (!err.empty()) {
      core_->notePlanError();
      std::fprintf(stderr, "driftd: inference request at step %lld failed: %s\n",
                   static_cast<long long>(k), err.c_str());
      usleep(idle_us);
      continue;
    }
    const double extra = latency_.sampleSteps();
    if (extra > 0) usleep(static_cast<useconds_t>(extra * step_s * 1e6));
    core_->complete(req);
  }
}

}  // namespace drift::policy
