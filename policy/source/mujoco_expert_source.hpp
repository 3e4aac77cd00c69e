#pragma once
// MujocoExpertSource (policy.source mujoco_expert): the scripted pick-and-place expert
// (hal/mujoco/pick_place_expert.hpp) as a chunk source. At its first step (and after every
// reset) it reads the scene's ground truth from the MuJoCo HAL's TruthBoard, plans the keyframes
// and publishes minimum-jerk chunks through the writer API like the trajectory source: a chunk
// covers [k, k + H) and the next one is published when `republish_rows` rows remain, aligned
// at the current step, so consecutive chunks agree exactly on their overlap. After the last
// keyframe it holds the final pose.
//
// Thread contract: attachTruth() before start(); start()/stop() from the owner thread; the
// source runs its own non-RT thread.

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/mujoco/pick_place_expert.hpp"
#include "hal/mujoco/truth_board.hpp"
#include "policy/source/chunk_source.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/state_board.hpp"

namespace drift::policy {

class MujocoExpertSource final : public ChunkSource {
 public:
  static Result<std::unique_ptr<MujocoExpertSource>> create(const config::Config& cfg,
                                                            rt::ShmSegment& seg);
  ~MujocoExpertSource() override;
  MujocoExpertSource(const MujocoExpertSource&) = delete;
  MujocoExpertSource& operator=(const MujocoExpertSource&) = delete;

  // The MuJoCo HAL's ground truth (outlives this source).
  void attachTruth(const hal::TruthBoard* truth) { truth_ = truth; }

  const char* name() const override { return "mujoco_expert"; }
  Result<void> start() override;
  void stop() override;
  void addToReport(nlohmann::ordered_json& driftd) const override;

  // One planning step (what the thread does each wake-up); public for deterministic tests.
  bool stepOnce();

 private:
  MujocoExpertSource(const config::Config& cfg, rt::ShmSegment& seg, rt::ChunkWriter w,
                     std::unique_ptr<hal::PickPlaceExpert> e);
  void run();

  const config::Config& cfg_;
  rt::ChunkWriter writer_;
  std::unique_ptr<hal::PickPlaceExpert> expert_;
  const hal::TruthBoard* truth_ = nullptr;
  rt::StateBoard board_;
  uint32_t h_;
  uint32_t d_;
  uint32_t republish_rows_;
  std::vector<hal::ExpertKeyframe> plan_;  // empty until planned (sampleExpertPlan)
  std::string plan_error_;
  bool have_origin_ = false;
  int64_t k_origin_ = 0;
  uint64_t epoch_ = 0;
  int64_t last_start_ = 0;
  bool have_chunk_ = false;
  std::vector<float> rows_;
  std::vector<double> q_;
  std::thread thread_;
  // stop_: release by stop(), acquire by the source thread each wake-up.
  std::atomic<bool> stop_{false};
  // Relaxed counters read by the daemon's report.
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> rejected_{0};
  std::atomic<uint64_t> plans_{0};
  // plan_failed_: release after plan_error_ is written, acquire by addToReport().
  std::atomic<bool> plan_failed_{false};
};

}  // namespace drift::policy
