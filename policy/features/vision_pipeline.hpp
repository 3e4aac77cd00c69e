#pragma once
// VisionPipeline: the daemon's vision side (docs/vision.md). Owns
//   - the cameras (one capture thread each, policy/sensors) and the observation board they
//     write through ObservationWriter (frame + paired robot state + action step),
//   - the feature board, written by the configured backbone: the built-in encoder thread
//     (source builtin), an external process (shm: tools/drift_vision.py), or the daemon's
//     DDS bridge (dds; daemon/dds_vision_bridge),
// and is the inference worker's FeatureProvider: acquire() hands out the newest features
// only if every camera is fresh and the features' observation is young enough.
//
// Thread contract: create/start/stop/statsJson from the owner (daemon) thread; acquire()
// from the inference thread; the capture and encoder threads are internal.

#include <memory>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/boards/feature_board.hpp"
#include "policy/boards/observation_board.hpp"
#include "policy/features/builtin_source.hpp"
#include "policy/features/feature_config.hpp"
#include "policy/features/feature_provider.hpp"
#include "policy/features/observation_writer.hpp"
#include "policy/sensors/camera.hpp"
#include "rt/shm_segment.hpp"

namespace drift::policy {

class VisionPipeline final : public FeatureProvider {
 public:
  // `vl_dim`: the head's token width (the feature board's D). Creates both boards (shm,
  // mode of queue.mode), parses the cameras and, for source builtin, loads the encoder.
  static Result<std::unique_ptr<VisionPipeline>> create(const config::Config& cfg,
                                                        const FeatureSourceConfig& f,
                                                        rt::ShmSegment& seg, int vl_dim);
  ~VisionPipeline() override;
  VisionPipeline(const VisionPipeline&) = delete;
  VisionPipeline& operator=(const VisionPipeline&) = delete;

  Result<void> start();  // capture threads (+ encoder thread)
  void stop();
  void beat(int64_t now_ns) { obs_.beat(now_ns); }

  FeatureGate acquire(int64_t now_ns, FeatureView& out) override;

  ObservationBoard& observations() { return obs_; }
  FeatureBoard& features() { return feat_; }
  const std::vector<sensors::CameraConfig>& cameras() const { return cams_cfg_; }
  const FeatureSourceConfig& config() const { return f_; }
  // {"source":..., "cameras":[...], "encoder":{...}, "board":{...}} for the report.
  std::string statsJson() const;
  // Why the last acquire() said no (static text + camera), for the status line.
  std::string lastRefusal() const;

 private:
  VisionPipeline(const FeatureSourceConfig& f, std::vector<sensors::CameraConfig> cams,
                 ObservationBoard obs, FeatureBoard feat, rt::ShmSegment& seg, uint32_t joints);

  FeatureSourceConfig f_;
  std::vector<sensors::CameraConfig> cams_cfg_;
  ObservationBoard obs_;
  FeatureBoard feat_;
  ObservationWriter writer_;
  std::vector<std::unique_ptr<sensors::CameraCapture>> cams_;
  std::unique_ptr<BuiltinFeatureSource> builtin_;
  std::vector<int64_t> staleness_ns_;
  // acquire()'s copy of the newest features (inference thread only).
  FeatureMeta meta_{};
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
