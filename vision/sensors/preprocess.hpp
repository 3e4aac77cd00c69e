#pragma once
// Frame preprocessing (docs/cameras.md#preprocessing).
//
// Two stages, because the two consumers want different things:
//   1. Preprocessor::toRgb(): a captured BGR frame -> [H, W, 3] u8, resized per config
//      (letterbox / crop / stretch) and in RGB order (or BGR if `rgb: false`). This is the
//      image the observation board stores and an external backbone reads.
//   2. normalizeChw(): that u8 HWC image -> float [3, H, W], (v / 255 - mean[c]) / std[c].
//      This is the tensor the built-in encoder consumes.
// Both write into buffers the caller allocated once; neither allocates in steady state.

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "vision/sensors/camera_config.hpp"

namespace drift::vision {

// Not thread-safe: one per capture thread. The resampling tables and the intermediate buffer
// are built for a source size and kept, so a stream of frames of one size allocates only on
// the first frame (and again if the size changes). The resampler is our own separable one
// (area average when shrinking, bilinear with OpenCV's half-pixel convention when enlarging)
// because cv::resize builds its tables on the heap at every call.
class Preprocessor {
 public:
  explicit Preprocessor(const PreprocessConfig& cfg);

  int width() const { return cfg_.width; }
  int height() const { return cfg_.height; }
  size_t rgbBytes() const { return static_cast<size_t>(cfg_.width) * cfg_.height * 3; }
  const PreprocessConfig& config() const { return cfg_; }

  // `bgr`: CV_8UC3 (BGR), CV_8UC1 (gray) or CV_8UC4 (BGRA), any size. `rgb_hwc` must hold
  // rgbBytes(). Throws std::invalid_argument on another type or a short buffer (the capture
  // thread counts that as a grab error).
  void toRgb(const cv::Mat& bgr, std::span<uint8_t> rgb_hwc);

  // Which part of a src_w x src_h source is used (crop: the centered window with the output's
  // aspect ratio; otherwise all of it) and where it lands in the output (letterbox: centered,
  // aspect kept, the rest is pad_value; otherwise the whole output).
  struct Geometry {
    cv::Rect src;
    cv::Rect dst;
  };
  Geometry geometry(int src_w, int src_h) const;

 private:
  // Taps of one axis: output i = sum over t < count[i] of src[first[i] + t] * w[i * k + t].
  struct Axis {
    std::vector<int> first;
    std::vector<int> count;
    std::vector<float> w;
    int k = 0;  // max taps per output
  };
  static void buildAxis(int src_len, int dst_len, Axis& a);
  void prepare(int src_w, int src_h, int channels);

  PreprocessConfig cfg_;
  int prepared_w_ = -1;  // source size and channels the tables are built for
  int prepared_h_ = -1;
  int prepared_cn_ = -1;
  Geometry geom_;
  Axis ax_;                         // over the columns of geom_.src
  Axis ay_;                         // over its rows
  std::vector<float> vacc_;         // vertical pass: one row of the used source columns
  std::array<uint8_t, 3> order_{};  // output channel c <- BGR channel order_[c]
};

// chw[c][y][x] = (rgb_hwc[y][x][c] / 255 - mean[c]) / stddev[c]. `rgb_hwc` holds w*h*3 bytes,
// `chw` w*h*3 floats. Channel c is in the order of rgb_hwc (RGB unless `rgb: false`).
void normalizeChw(std::span<const uint8_t> rgb_hwc, int w, int h, const std::array<float, 3>& mean,
                  const std::array<float, 3>& stddev, std::span<float> chw);

}  // namespace drift::vision
