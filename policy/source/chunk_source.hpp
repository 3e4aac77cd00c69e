#pragma once
// ChunkSource: whatever writes the chunk queue of one driftd (policy.source), behind one
// interface so that the daemon wires, starts, stops and reports every kind alike:
//   trajectory  TrajectorySource   plays waypoints through the writer API
//   builtin     InferenceWorker    the asynchronous DrifOv head (or the scripted planner)
//   external    ExternalSource     another process holds the writer lease (docs/queue.md);
//                                  driftd only observes it through the queue header
//
// Thread contract: every member from the owner (daemon) thread; a source may run its own
// non-RT thread between start() and stop().

#include <atomic>
#include <memory>
#include <span>

#include <nlohmann/json.hpp>

#include "config/config.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/shm_segment.hpp"

namespace drift::policy {

class ChunkSource {
 public:
  virtual ~ChunkSource() = default;
  // The policy.source value this object implements ("trajectory", "builtin", "external").
  virtual const char* name() const = 0;
  // Starts publishing (or observing); the executor is already ticking on real state.
  virtual Result<void> start() = 0;
  // Stops and joins; idempotent, safe without start().
  virtual void stop() = 0;
  // Adds this source's counters to the report's "driftd" object, under the keys that the
  // report documents for it (docs/operations.md): "worker" for builtin,
  // "trajectory_chunks_published" for trajectory, "external" for external.
  virtual void addToReport(nlohmann::ordered_json& driftd) const = 0;

 protected:
  ChunkSource() = default;
  ChunkSource(const ChunkSource&) = default;
  ChunkSource& operator=(const ChunkSource&) = default;
};

// The source for cfg.policy.source, created on `seg` (the daemon's segment, outliving it).
// The publish of the planned sources (trajectory file, MuJoCo expert): `h` rows planned at step
// k (start = observation = k, source 1, no mask), the outcome counted in `published` /
// `rejected` (relaxed: statistics). True when the chunk was published.
bool publishPlannedChunk(rt::ChunkWriter& writer, std::span<const float> rows, uint32_t h,
                         int64_t k, uint64_t epoch, std::atomic<uint64_t>& published,
                         std::atomic<uint64_t>& rejected);

Result<std::unique_ptr<ChunkSource>> makeChunkSource(const config::Config& cfg,
                                                     rt::ShmSegment& seg);

}  // namespace drift::policy
