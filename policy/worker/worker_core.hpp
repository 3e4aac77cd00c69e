#pragma once
// WorkerCore: the asynchronous inference logic, free of threads and clocks so that the daemon's
// worker thread and the evaluation tool (simulated time) run the very same code.
//
//   wantsRequest(k)  trigger: no chunk yet, rows left <= d_est + margin (adaptive), or period
//   begin(k, q)      snapshot at k0 = k: committed prefix of L rows from the last published
//                    chunk (held last row as padding, never zeros), offset = d_est
//   [planner.plan(request.input(), ...) — and, in the daemon, the inference latency]
//   complete(req)    stitch by strategy, copy committed rows bit-identically, publish at k0;
//                    discarded if the epoch moved on (reset / e-stop while in flight)
//
// Thread contract: one thread.

#include <array>
#include <atomic>
#include <deque>
#include <span>
#include <vector>

#include "policy/worker/delay_estimator.hpp"
#include "policy/worker/planner.hpp"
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
  std::atomic<uint64_t> adoptions_seen{0};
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
};

class WorkerCore {
 public:
  WorkerCore(const WorkerConfig& w, uint32_t horizon, uint32_t dims, rt::ChunkWriter& writer,
             bool planner_conditioned);

  void ingestAdoptions(const rt::TelemetryBlock& t);
  void noteAdoption(int64_t delay_steps);
  bool wantsRequest(int64_t k) const;
  void begin(int64_t k, std::span<const double> q, WorkerRequest& req);
  CompleteResult complete(WorkerRequest& req);

  void notePlanError() { stats_.plan_errors.fetch_add(1, std::memory_order_relaxed); }
  const WorkerStats& stats() const { return stats_; }
  const DelayEstimator& estimator() const { return est_; }
  uint64_t lastPublishedSeq() const { return last_seq_; }

 private:
  struct Published {
    bool valid = false;
    int64_t start = 0;
    uint32_t rows = 0;
    std::vector<float> data;
  };
  struct Prediction {
    int64_t start;
    std::vector<float> rows;
  };
  void syncEpoch(uint64_t epoch);
  float oldRow(int64_t step, uint32_t j) const;

  WorkerConfig w_;
  uint32_t h_;
  uint32_t d_;
  rt::ChunkWriter& writer_;
  bool conditioned_;
  DelayEstimator est_;
  Published last_;
  std::deque<Prediction> history_;  // ensemble strategy
  // k0 - obs_step of recently published chunks by seq: an adoption's measured delay minus
  // this is the execution offset (what d_est estimates), the observation's age excluded.
  struct ObsLag {
    uint64_t seq = 0;
    int64_t lag = 0;
  };
  std::array<ObsLag, 32> obs_lag_{};
  uint64_t last_seq_ = 0;
  uint64_t epoch_ = 0;
  int64_t last_request_k_ = -1;
  uint64_t adoption_index_ = 0;
  std::vector<float> stitched_;
  WorkerStats stats_;
};

}  // namespace drift::policy
