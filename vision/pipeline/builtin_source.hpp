#pragma once
// BuiltinFeatureSource (`policy.features.source: builtin`): a non-RT thread that runs the
// built-in vision encoder (vision/encoder) on the newest frame of every camera from the
// observation board and writes the tokens to the feature board, stamped with the frames they
// came from. It is the in-process twin of an external backbone (tools/drift_vision.py): it
// uses the very same boards.
//
// It encodes only a complete, fresh set (every camera has a frame not older than its
// max_staleness_s) that differs from the last one encoded, at most rate_hz times a second.
//
// Thread contract: start()/stop()/stats from the owner thread.

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "policy/features/feature_config.hpp"
#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {

class BuiltinFeatureSource {
 public:
  // `staleness_ns[c]`: camera c's max_staleness_s in ns. The boards outlive the source.
  static Result<std::unique_ptr<BuiltinFeatureSource>> create(const config::FeatureSourceConfig& f,
                                                              const ObservationBoard& obs,
                                                              FeatureBoard& feat,
                                                              std::vector<int64_t> staleness_ns);
  ~BuiltinFeatureSource();
  BuiltinFeatureSource(const BuiltinFeatureSource&) = delete;
  BuiltinFeatureSource& operator=(const BuiltinFeatureSource&) = delete;

  Result<void> start();
  void stop();
  // One encoding attempt at `now_ns` (the thread's body; tests call it directly). Returns
  // true if features were written.
  bool step(int64_t now_ns);

  struct Stats {
    uint64_t encodings = 0;
    uint64_t skipped_stale = 0;  // a camera's newest frame was too old: nothing encoded
    uint64_t skipped_busy = 0;   // a board read raced the writer for every attempt
    uint64_t errors = 0;
    int64_t last_encode_ns = 0;  // duration of the last encode (ns)
    int64_t max_encode_ns = 0;
  };
  Stats stats() const;
  std::string statsJson() const;
  const EncoderDims& dims() const { return enc_.dims(); }

 private:
  BuiltinFeatureSource(VisionEncoder enc, const config::FeatureSourceConfig& f,
                       const ObservationBoard& obs, FeatureBoard& feat,
                       std::vector<int64_t> staleness_ns);
  void run();

  VisionEncoder enc_;
  const ObservationBoard& obs_;
  FeatureBoard& feat_;
  std::vector<int64_t> staleness_ns_;
  int64_t period_ns_;
  uint32_t n_cam_;
  std::vector<int32_t> text_ids_;
  std::vector<ObservationMeta> metas_;
  std::vector<uint64_t> last_seq_;
  std::vector<std::vector<uint8_t>> rgb_;
  std::vector<std::vector<float>> chw_;
  std::vector<std::span<const float>> views_;
  std::vector<float> tokens_;
  std::vector<uint8_t> is_image_;
  std::vector<uint8_t> valid_;
  std::thread thread_;
  std::mutex mu_;  // guards stop_ for the condition variable
  std::condition_variable cv_;
  bool stop_ = false;
  // Relaxed counters: written by the source's thread, read by stats().
  std::atomic<uint64_t> encodings_{0}, skipped_stale_{0}, skipped_busy_{0}, errors_{0};
  std::atomic<int64_t> last_encode_ns_{0}, max_encode_ns_{0};
};

}  // namespace drift::vision
