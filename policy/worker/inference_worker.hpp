#pragma once
// InferenceWorker: the non-RT inference thread of `policy.source: builtin`. Runs the planner
// (the DrifOv head, or the scripted reference policy) while the current chunk executes and
// publishes overlap-conditioned chunks through the queue's writer API (WorkerCore). Never two
// requests in flight: one thread, one request at a time.
//
// Thread contract: start()/stop()/stats from the owner thread; the worker runs its own thread
// (SCHED_OTHER, or SCHED_FIFO below the executor, pinned to policy.builtin.cpus).

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "policy/features/feature_provider.hpp"
#include "policy/source/chunk_source.hpp"
#include "policy/worker/planner.hpp"
#include "policy/worker/sim_scene.hpp"
#include "policy/worker/worker_core.hpp"
#include "rt/sim_lockstep.hpp"
#include "rt/state_board.hpp"

namespace drift::policy {

// Samples the artificial inference latency (in steps) of policy.builtin.inject_latency.
class LatencyInjector {
 public:
  explicit LatencyInjector(const LatencyInjection& l) : l_(l), rng_(l.seed) {}
  double sampleSteps();

 private:
  LatencyInjection l_;
  std::mt19937_64 rng_;
};

class InferenceWorker final : public ChunkSource {
 public:
  static Result<std::unique_ptr<InferenceWorker>> create(const config::Config& cfg,
                                                         rt::ShmSegment& seg);
  // Required before start() when policy.features is not `sim`: the worker then runs only on
  // features the provider hands out. Owned by the caller; outlives the worker's thread.
  void attachFeatures(FeatureProvider* features) { features_ = features; }
  // Required before start() with inject_latency sim_steps: the handshake with the RT loop
  // (owned by the caller; outlives the worker's thread). stop() releases it.
  void attachLockstep(rt::SimLockstep* l) {
    lockstep_ = l;
    core_->setLockstep(l != nullptr);
  }
  // The head's token width (what a feature board must hold); 0 for the scripted planner.
  int vlDim() const { return planner_->vlDim(); }
  ~InferenceWorker() override;
  InferenceWorker(const InferenceWorker&) = delete;
  InferenceWorker& operator=(const InferenceWorker&) = delete;

  const char* name() const override { return "builtin"; }
  Result<void> start() override;
  void stop() override;
  // Adds "worker": statsJson().
  void addToReport(nlohmann::ordered_json& driftd) const override;
  const WorkerStats& stats() const { return core_->stats(); }
  const WorkerConfig& config() const { return w_; }
  uint64_t goalsReached() const { return goals_reached_.load(std::memory_order_relaxed); }
  uint64_t cacheHits() const { return cache_hits_.load(std::memory_order_relaxed); }
  const FeatureGateStats& gateStats() const { return gate_; }
  // Provenance of a published chunk (camera features): which observation it came from.
  struct Provenance {
    uint64_t chunk_seq = 0;
    int64_t k0 = 0;
    int64_t obs_step = 0;
    uint64_t feature_seq = 0;
    uint64_t frame_seq0 = 0;
    int64_t obs_capture_ns = 0;
    int64_t obs_state_ns = 0;
    int64_t request_ns = 0;  // when the request started (CLOCK_MONOTONIC)
    int64_t publish_ns = 0;  // when the chunk was published
  };
  std::vector<Provenance> recentChunks() const;
  std::string plannerName() const { return planner_->name(); }
  // The worker's counters (requests, stitching, feature gate, recent chunk provenance).
  nlohmann::ordered_json statsJson() const;

 private:
  InferenceWorker(const config::Config& cfg, rt::ShmSegment& seg, WorkerConfig w,
                  rt::ChunkWriter writer, std::unique_ptr<ChunkPlanner> planner);
  void noteProvenance(const Provenance& p);
  // The worker thread. With inject_latency sim_steps (a SimLockstep attached) it runs one pass
  // per action step of the RT loop, which waits for it: the request planned at k0 is published
  // at exactly k0 + steps.
  void run();

  const config::Config& cfg_;
  rt::ShmSegment& seg_;
  WorkerConfig w_;
  rt::ChunkWriter writer_;
  std::unique_ptr<ChunkPlanner> planner_;
  std::unique_ptr<WorkerCore> core_;
  SimScene scene_;
  LatencyInjector latency_;
  rt::StateBoard board_;
  std::thread thread_;
  // stop_: release by stop(), acquire by the worker thread each iteration.
  std::atomic<bool> stop_{false};
  // Relaxed counters for the report.
  std::atomic<uint64_t> goals_reached_{0};
  std::atomic<uint64_t> cache_hits_{0};
  FeatureProvider* features_ = nullptr;
  rt::SimLockstep* lockstep_ = nullptr;
  FeatureGateStats gate_;
  mutable std::mutex prov_mu_;  // guards prov_ (worker thread writes, report reads)
  std::array<Provenance, 64> prov_{};
  uint64_t prov_n_ = 0;
};

}  // namespace drift::policy
