#pragma once
// A synthetic test pattern at the requested size and rate: the top half encodes the frame
// index in a 4 x 4 grid of black/white blocks (bit i at row i / 4, column i % 4, most
// significant first), the bottom half is a gradient that moves with the index. The blocks are
// large, so decodeFrameIndex() still reads them after JPEG compression and after any
// resize that keeps the geometry (tests write the same code into real video files).

#include <cstdint>

#include "vision/sensors/frame_source.hpp"

namespace drift::vision {

inline constexpr int kFrameIndexBits = 16;  // the index is encoded modulo 65536

// Draws the pattern for `index` into `bgr` (created as rows x cols CV_8UC3 if needed).
void drawTestPattern(cv::Mat& bgr, int cols, int rows, uint64_t index);
// The index (mod 65536) of a pattern frame of any channel order (CV_8UC1/3/4), or -1 if a
// block is not clearly black or white (not a pattern frame, or too damaged).
int64_t decodeFrameIndex(const cv::Mat& image);

class PatternSource final : public FrameSource {
 public:
  explicit PatternSource(const CameraConfig& cfg);

  Result<void> open() override;
  GrabStatus grab(cv::Mat& bgr) override;
  void close() override { open_ = false; }
  std::string describe() const override;
  double paceFps() const override { return fps_; }

 private:
  int width_;
  int height_;
  double fps_;
  uint64_t next_index_ = 0;  // keeps counting across reopens
  bool open_ = false;
};

}  // namespace drift::vision
