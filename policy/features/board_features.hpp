#pragma once
// BoardFeatures: driftd's side of the vision boards (docs/vision.md). Creates the observation
// board and the feature board in shm (names from policy.features, mode of queue.mode) and is
// the inference worker's FeatureProvider: acquire() hands out the newest features only if every
// camera's newest frame is fresh and the features' observation is young enough.
//
// The cameras, the built-in encoder and the DDS bridge run in another process (drift-vision,
// vision/) or in an external backbone: this class only reads what they wrote, so driftd links
// no camera or video library, and a dead or crashed vision process only makes frames and
// features stale (no request starts), never reaches the executor.
//
// Thread contract: create/beat/statsJson/lastRefusal from the owner (daemon) thread; acquire()
// from the inference thread.

#include <memory>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/features/feature_config.hpp"
#include "policy/features/feature_provider.hpp"
#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"
#include "vision/sensors/camera_config.hpp"

namespace drift::policy {

class BoardFeatures final : public FeatureProvider {
 public:
  // `vl_dim`: the head's token width (the feature board's D). Parses the cameras (names and
  // preprocess size: the observation board's geometry) and creates both boards.
  static Result<std::unique_ptr<BoardFeatures>> create(const config::Config& cfg,
                                                       const FeatureSourceConfig& f, int vl_dim);
  ~BoardFeatures() override = default;
  BoardFeatures(const BoardFeatures&) = delete;
  BoardFeatures& operator=(const BoardFeatures&) = delete;

  // The daemon's liveness on the observation board: drift-vision reconnects when it stops.
  void beat(int64_t now_ns) { obs_.beat(now_ns); }

  FeatureGate acquire(int64_t now_ns, FeatureView& out) override;

  vision::ObservationBoard& observations() { return obs_; }
  vision::FeatureBoard& features() { return feat_; }
  const std::vector<vision::CameraConfig>& cameras() const { return cams_cfg_; }
  const FeatureSourceConfig& config() const { return f_; }
  // {"source":..., "frame_seq":{camera: seq}, "board_...":...} for the report.
  std::string statsJson() const;
  // Why the last acquire() said no (static text + camera), for the status line.
  std::string lastRefusal() const;

 private:
  BoardFeatures(const FeatureSourceConfig& f, std::vector<vision::CameraConfig> cams,
                vision::ObservationBoard obs, vision::FeatureBoard feat);

  FeatureSourceConfig f_;
  std::vector<vision::CameraConfig> cams_cfg_;
  vision::ObservationBoard obs_;
  vision::FeatureBoard feat_;
  std::vector<int64_t> staleness_ns_;
  // acquire()'s copy of the newest features (inference thread only).
  vision::FeatureMeta meta_{};
  std::vector<float> tokens_;
  std::vector<uint8_t> is_image_;
  std::vector<uint8_t> valid_;
  bool have_ = false;
  // Relaxed counters / last reason (inference thread writes, report reads).
  std::atomic<uint64_t> board_corrupt_{0}, board_nonfinite_{0}, board_busy_{0}, from_future_{0},
      foreign_frames_{0};
  std::atomic<int> last_refusal_{0};
  std::atomic<int> last_refusal_camera_{-1};
  std::atomic<int64_t> last_feature_age_ns_{0};
};

}  // namespace drift::policy
