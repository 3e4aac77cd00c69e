#pragma once
// WorkerCore: the asynchronous inference logic, free of threads and clocks so that the daemon's
// worker thread and the evaluation tool (simulated time) run the very same code.
//
//   wantsRequest(k)  trigger: no chunk yet, rows left <= d_est + margin (adaptive), or period;
//                    strategy synchronous: only once the running chunk has ended
//   begin(k, q)      snapshot at k0 = k: committed prefix of L rows from what the executor will
//                    run (QueueView: the adopted chunk, then a late candidate; last row held,
//                    never zeros), offset = d_est
//   [planner.plan(request.input(), ...) — and, in the daemon, the inference latency]
//   complete(req)    stitch by strategy, copy committed rows bit-identically, publish at k0;
//                    discarded if the epoch moved on (reset / e-stop while in flight)
//
// Thread contract: one thread.

#include <algorithm>
#include <array>
#include <atomic>
#include <deque>
#include <span>
#include <vector>

#include "policy/worker/delay_estimator.hpp"
#include "policy/worker/planner.hpp"
#include "policy/worker/queue_view.hpp"
#include "policy/worker/worker_config.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/telemetry.hpp"

namespace drift::policy {

// Counters of the worker (relaxed atomics: written by the worker thread, read by the daemon's
// report and status).
struct WorkerStats {
  std::atomic<uint64_t> requests{0};
  std::atomic<uint64_t> published{0};
  std::atomic<uint64_t> publish_rejected{0};
  std::atomic<uint64_t> discarded_epoch{0};  // finished after a reset/e-stop: not published
  std::atomic<uint64_t> zero_prefix{0};      // no chunk covered k0: unconditioned request
  std::atomic<uint64_t> prefix_short{0};     // d_est > L: offset clamped to L (see docs)
  std::atomic<uint64_t> prefix_mismatch{0};  // planner output differed on committed rows
  std::atomic<uint64_t> plan_errors{0};
  std::atomic<uint64_t> nonfinite_input{0};  // requests refused: NaN/Inf in state or VL tokens
  std::atomic<uint64_t> backoffs{0};         // waits after consecutive failures (see docs)
  std::atomic<uint64_t> adoptions_seen{0};
  // Delay governor (docs/inference.md): chunks held back / stretched / planned in sync while the
  // delay exceeded the trained maximum offset or the committed prefix expired, how many
  // episodes of excess began, and which condition triggered (a chunk may count in both).
  std::atomic<uint64_t> governor_hold{0};
  std::atomic<uint64_t> governor_slow{0};
  std::atomic<uint64_t> governor_sync{0};
  std::atomic<uint64_t> governor_episodes{0};
  std::atomic<uint64_t> governor_delay_triggers{0};
  std::atomic<uint64_t> governor_expiry_triggers{0};
  std::atomic<int64_t> governor_last_excess_delay{-1};  // steps, of the last governed chunk
  std::atomic<int64_t> governor_last_excess_step{-1};   // k at its completion
  std::atomic<uint32_t> governor_last_trigger{0};       // rt::kGovernorTrigger* bits
  std::atomic<uint32_t> governor_engaged{0};            // 1 while the delay is in excess
  std::atomic<uint32_t> max_offset_steps{0};            // the bound in force
  std::atomic<uint32_t> d_est{0};
  std::atomic<uint32_t> last_prefix_len{0};
};

struct WorkerRequest {
  int64_t k0 = 0;
  // Step of the observation the chunk is computed from (the camera frame's step when features
  // come from cameras); -1 = k0 (simulated features, taken at the request).
  int64_t obs_step = -1;
  uint64_t epoch = 0;
  uint32_t prefix_len = 0;
  uint32_t offset = 0;
  uint32_t d_est = 0;
  bool sync = false;  // governor `sync`: planned at the end of the running chunk with offset 0
  // End (exclusive step) of what the executor will run, as known at begin(); -1 = nothing
  // covered k0 (or a sync request). The chunk's committed prefix expires when it arrives at or
  // after this step.
  int64_t run_end = -1;
  std::vector<double> q;
  std::vector<float> prefix;  // [L, D]
  std::vector<uint8_t> prefix_mask;
  std::vector<float> out;  // [H, D], filled by the planner
  PlanInput input() const;
};

struct CompleteResult {
  bool published = false;
  bool discarded = false;
  rt::RejectReason reason = rt::RejectReason::kNone;
  int64_t start_step = 0;
  // Governor: the fallback applied to this chunk (none when the delay was within bounds),
  // and the edges of an episode of excess (the caller logs them: once per episode).
  bool governed = false;
  config::GovernorPolicy policy = config::GovernorPolicy::kHold;
  bool excess_began = false;
  bool excess_ended = false;
  int64_t delay_steps = 0;  // the delay measured at completion (k_now - k0)
  uint32_t trigger = 0;     // rt::kGovernorTrigger* bits of this completion (0 = within bounds)
  int64_t rows_left = -1;   // rows the running chunk still had at k0 (-1: none covered k0)
  double stretch = 1.0;     // governor `slow`: the factor the suffix was stretched by
};

// How long the worker waits after consecutive failed requests (plan error or a refused
// publish): base, 2 x base, 4 x base ... up to max_us, back to base after a success, so a
// worker whose every plan fails (non-finite weights that slipped through, a broken feature
// source) waits instead of spinning. The 1st, 2nd, 4th, 8th ... failure in a row is logged.
class FailureBackoff {
 public:
  explicit FailureBackoff(uint32_t base_us, uint32_t max_us = 500'000)
      : base_us_(base_us), max_us_(max_us) {}
  // One more failure in a row: the wait before the next attempt.
  uint32_t fail() {
    ++consecutive_;
    const auto shift = static_cast<uint32_t>(std::min<uint64_t>(consecutive_ - 1, 20));
    return static_cast<uint32_t>(std::min<uint64_t>(uint64_t{base_us_} << shift, max_us_));
  }
  void succeed() { consecutive_ = 0; }
  uint64_t consecutive() const { return consecutive_; }
  bool logThisOne() const { return (consecutive_ & (consecutive_ - 1)) == 0; }

 private:
  uint32_t base_us_;
  uint32_t max_us_;
  uint64_t consecutive_ = 0;
};

class WorkerCore {
 public:
  WorkerCore(const WorkerConfig& w, uint32_t horizon, uint32_t dims, rt::ChunkWriter& writer,
             bool planner_conditioned);

  void ingestAdoptions(const rt::TelemetryBlock& t);
  void noteAdoption(int64_t delay_steps);
  bool wantsRequest(int64_t k) const;
  // Lock-step (inject_latency sim_steps): the first step after k at which wantsRequest() can
  // turn true if nothing but the step changes (k + 1 while a chunk is undecided, or with
  // nothing to run), so the RT loop may run until then without waiting for the worker.
  int64_t nextRequestStep(int64_t k) const;
  void begin(int64_t k, std::span<const double> q, WorkerRequest& req);
  CompleteResult complete(WorkerRequest& req);

  void notePlanError(bool nonfinite = false) {
    stats_.plan_errors.fetch_add(1, std::memory_order_relaxed);
    if (nonfinite) stats_.nonfinite_input.fetch_add(1, std::memory_order_relaxed);
  }
  // The trained maximum execution offset of the planner (-1: not stated). Unless
  // policy.builtin.governor.max_offset_steps overrides it, a missing value falls back to the
  // prefix bound H - 1; returns false then (the caller warns).
  bool setTrainedMaxOffset(int steps);
  int maxOffsetSteps() const { return max_offset_; }
  void noteBackoff() { stats_.backoffs.fetch_add(1, std::memory_order_relaxed); }
  const WorkerStats& stats() const { return stats_; }
  const DelayEstimator& estimator() const { return est_; }
  // inject_latency sim_steps: the step does not move while the worker works, so a synchronous
  // chunk starts at the very step it is published (else at the next one, as it may arrive late
  // in the current step).
  void setLockstep(bool on) { lockstep_ = on; }
  uint64_t lastPublishedSeq() const { return last_seq_; }

 private:
  struct Prediction {
    int64_t start;
    std::vector<float> rows;
  };
  void syncEpoch(uint64_t epoch);
  float oldRow(int64_t step, uint32_t j) const;
  void stretchSuffix(const WorkerRequest& req, double factor);
  CompleteResult completeGoverned(WorkerRequest& req);
  // Stores the governor's counters and state into the shm telemetry block (the worker is its
  // only writer).
  void exportGovernor();

  WorkerConfig w_;
  uint32_t h_;
  uint32_t d_;
  rt::ChunkWriter& writer_;
  rt::GovernorTelemetry& gov_tel_;
  bool conditioned_;
  DelayEstimator est_;
  QueueView view_;
  std::deque<Prediction> history_;  // ensemble strategy
  uint64_t last_seq_ = 0;
  uint64_t adopted_seen_ = 0;  // highest seq in the adoption log
  uint64_t epoch_ = 0;
  int64_t last_request_k_ = -1;
  uint64_t adoption_index_ = 0;
  std::vector<float> stitched_;
  WorkerStats stats_;
  int max_offset_ = 0;
  bool lockstep_ = false;
  bool excess_ = false;  // the last completion measured a delay above max_offset_
  bool sync_ = false;    // governor `sync` engaged: request only at the end of the running chunk
  std::array<uint64_t, 8> sync_seqs_{};  // seqs of the last sync chunks published
  size_t sync_next_ = 0;
};

}  // namespace drift::policy
