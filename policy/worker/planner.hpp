#pragma once
// ChunkPlanner: what produces the H x D rows of a new chunk from a snapshot. The worker owns
// the timing, the prefix, the stitching and the publication; a planner only plans.
//   HeadPlanner      the DrifOv head on `sim` features (policy.builtin.planner: head)
//   ScriptedPlanner  a scripted reference policy toward the scene's goals (evaluation), so
//                    that the runtime can be evaluated independently of model quality.

#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/features/feature_view.hpp"
#include "policy/head/drifov_head.hpp"
#include "policy/worker/sim_scene.hpp"
#include "policy/worker/worker_config.hpp"

namespace drift::policy {

struct PlanInput {
  int64_t k0 = 0;                        // the chunk's first step
  std::span<const double> q;             // measured joint positions
  std::span<const float> prefix;         // [L, D] committed rows (physical units)
  std::span<const uint8_t> prefix_mask;  // [L, D]
  uint32_t prefix_len = 0;               // L
  uint32_t offset = 0;                   // d_est
  // Features from cameras/backbone (policy.features other than sim); null = the planner
  // encodes the simulated scene itself (docs/sim_features.md).
  const FeatureView* features = nullptr;
};

class ChunkPlanner {
 public:
  virtual ~ChunkPlanner() = default;
  virtual std::string name() const = 0;
  // Fills out[H * D]. Returns an empty string on success, else the reason.
  virtual std::string plan(const PlanInput& in, SimScene& scene, std::span<float> out) = 0;
  // Whether the planner conditions on the prefix (DrifOv) or ignores it.
  virtual bool conditioned() const = 0;
  virtual uint64_t cacheHits() const { return 0; }
  // Whether the last failed plan() was refused for a non-finite input (state, VL tokens).
  virtual bool lastErrorNonFinite() const { return false; }
  virtual int vlDim() const { return 0; }
  // The largest execution offset the planner was trained for; -1 = not stated (untrained
  // planners, heads exported before the field).
  virtual int maxOffsetSteps() const { return -1; }
};

// The scripted planner's per-joint row-step bound for a config's robot and action rate.
std::vector<double> scriptedMaxStep(const config::Config& cfg);

Result<std::unique_ptr<ChunkPlanner>> makePlanner(const WorkerConfig& w, const config::Config& cfg);

class ScriptedPlanner final : public ChunkPlanner {
 public:
  // max_step: per joint, the largest step between rows (velocity_max / action_hz); empty = none.
  ScriptedPlanner(const WorkerConfig& w, uint32_t horizon, uint32_t dims,
                  std::vector<double> max_step = {});
  std::string name() const override { return "scripted"; }
  std::string plan(const PlanInput& in, SimScene& scene, std::span<float> out) override;
  bool conditioned() const override { return true; }

 private:
  std::vector<double> max_step_;
  double gain_;
  double damping_;
  double noise_;
  uint32_t h_;
  uint32_t d_;
  std::mt19937_64 rng_;
};

class HeadPlanner final : public ChunkPlanner {
 public:
  static Result<std::unique_ptr<HeadPlanner>> create(const WorkerConfig& w,
                                                     const config::Config& cfg);
  std::string name() const override { return "drifov-head"; }
  std::string plan(const PlanInput& in, SimScene& scene, std::span<float> out) override;
  bool conditioned() const override { return head_.dims().prefix_conditioning; }
  // The head's own count of requests that reused its memory K/V (same feature_seq).
  uint64_t cacheHits() const override { return head_.cacheStats().hits; }
  int maxOffsetSteps() const override { return head_.dims().max_offset_steps; }
  bool lastErrorNonFinite() const override { return last_nonfinite_; }
  const HeadDims& dims() const { return head_.dims(); }
  int vlDim() const override { return head_.dims().vl_dim; }

 private:
  HeadPlanner(DrifOvHead head, const WorkerConfig& w, uint32_t dims);
  DrifOvHead head_;
  int image_tokens_;
  int text_tokens_;
  uint32_t d_;
  std::vector<float> tokens_;
  std::vector<uint8_t> is_image_;
  std::vector<uint8_t> valid_;
  std::vector<float> state_;
  uint64_t last_feature_seq_ = 0;
  bool last_nonfinite_ = false;
};

}  // namespace drift::policy
