#pragma once
// TrajectorySource: plays a waypoint trajectory as action chunks through the queue's writer API
// (the same path the inference worker and external writers use).
//
// Timeline: at the first step k_origin it reads the measured state from the StateBoard and
// moves to waypoint 0 with a minimum-jerk segment of policy.trajectory.approach_time_s, then
// follows the waypoints (looping if configured). A chunk covers steps [k0, k0 + H); the next one
// is published when at most `republish_rows` rows of the current one remain, aligned at the
// current step, so consecutive chunks agree exactly on their overlap.
//
// Thread contract: start()/stop() from the owner thread; the source runs its own non-RT thread.

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "config/config.hpp"
#include "policy/source/chunk_source.hpp"
#include "policy/source/trajectory_file.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/state_board.hpp"

namespace drift::policy {

// policy.trajectory.file loaded for the robot of `cfg` and checked (times, positions inside the
// joint limits, a looped path that returns to its start). A pure function of the config and the
// file: driftd --check-config runs it (daemon/config_check.hpp) as start-up does.
Result<Trajectory> loadConfiguredTrajectory(const config::Config& cfg);

class TrajectorySource final : public ChunkSource {
 public:
  static Result<std::unique_ptr<TrajectorySource>> create(const config::Config& cfg,
                                                          rt::ShmSegment& seg);
  ~TrajectorySource() override;
  TrajectorySource(const TrajectorySource&) = delete;
  TrajectorySource& operator=(const TrajectorySource&) = delete;

  const char* name() const override { return "trajectory"; }
  Result<void> start() override;
  void stop() override;
  void addToReport(nlohmann::ordered_json& driftd) const override;

  // One planning step (what the thread does each wake-up); public for deterministic tests.
  // Returns true if a chunk was published.
  bool stepOnce();
  // Position of the planned path at absolute step k (after the origin is set).
  void plannedAt(int64_t k, double* q) const;
  uint64_t published() const { return published_.load(std::memory_order_relaxed); }
  uint64_t rejected() const { return rejected_.load(std::memory_order_relaxed); }

 private:
  TrajectorySource(const config::Config& cfg, rt::ShmSegment& seg, rt::ChunkWriter w, Trajectory t);
  void run();

  const config::Config& cfg_;
  rt::ShmSegment& seg_;
  rt::ChunkWriter writer_;
  Trajectory traj_;
  rt::StateBoard board_;
  uint32_t h_;
  uint32_t d_;
  uint32_t republish_rows_;
  bool have_origin_ = false;
  int64_t k_origin_ = 0;
  uint64_t epoch_ = 0;
  std::vector<double> q_start_;
  int64_t last_start_ = 0;
  bool have_chunk_ = false;
  std::vector<float> rows_;
  std::thread thread_;
  // stop_: release by stop(), acquire by the source thread each wake-up.
  std::atomic<bool> stop_{false};
  // Relaxed counters read by the daemon's report.
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> rejected_{0};
};

}  // namespace drift::policy
