#include "vision/sensors/pattern_source.hpp"

#include <opencv2/imgproc.hpp>

namespace drift::vision {

namespace {

constexpr int kGrid = 4;  // kGrid x kGrid blocks = kFrameIndexBits

// Block (row r, column c) of a cols x rows image: the grid covers the whole width and the
// top half of the height.
cv::Rect blockRect(int cols, int rows, int r, int c) {
  const int bw = cols / kGrid;
  const int bh = (rows / 2) / kGrid;
  return {c * bw, r * bh, bw, bh};
}

}  // namespace

void drawTestPattern(cv::Mat& bgr, int cols, int rows, uint64_t index) {
  bgr.create(rows, cols, CV_8UC3);
  const int top = rows / 2;
  // Moving gradient in the bottom half (and behind the blocks' rounding remainder).
  const auto shift = static_cast<int>(index % 256);
  for (int y = 0; y < rows; ++y) {
    auto* p = bgr.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x, p += 3) {
      p[0] = static_cast<uint8_t>((x + 4 * shift) & 0xFF);
      p[1] = static_cast<uint8_t>((y + 2 * shift) & 0xFF);
      p[2] = static_cast<uint8_t>(((x + y) / 2 + shift) & 0xFF);
    }
  }
  bgr.rowRange(0, top).setTo(cv::Scalar::all(0));
  const auto code = static_cast<uint32_t>(index % (uint64_t{1} << kFrameIndexBits));
  for (int bit = 0; bit < kFrameIndexBits; ++bit) {
    const bool one = ((code >> (kFrameIndexBits - 1 - bit)) & 1U) != 0;
    if (one) bgr(blockRect(cols, rows, bit / kGrid, bit % kGrid)).setTo(cv::Scalar::all(255));
  }
}

int64_t decodeFrameIndex(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U) return -1;
  uint32_t code = 0;
  for (int bit = 0; bit < kFrameIndexBits; ++bit) {
    const cv::Rect b = blockRect(image.cols, image.rows, bit / kGrid, bit % kGrid);
    if (b.width < 4 || b.height < 4) return -1;
    // The inner half of the block: JPEG ringing stays at the edges.
    const cv::Rect inner(b.x + b.width / 4, b.y + b.height / 4, b.width / 2, b.height / 2);
    const cv::Scalar m = cv::mean(image(inner));
    double v = 0.0;
    for (int c = 0; c < image.channels() && c < 3; ++c)
      v += m[c];
    v /= std::min(image.channels(), 3);
    if (v > 64.0 && v < 192.0) return -1;
    code = (code << 1) | (v >= 192.0 ? 1U : 0U);
  }
  return code;
}

PatternSource::PatternSource(const CameraConfig& cfg)
    : width_(cfg.width > 0 ? cfg.width : 640),
      height_(cfg.height > 0 ? cfg.height : 480),
      fps_(cfg.fps > 0 ? cfg.fps : 30.0) {}

Result<void> PatternSource::open() {
  open_ = true;
  return {};
}

GrabStatus PatternSource::grab(cv::Mat& bgr) {
  if (!open_) return GrabStatus::kError;
  drawTestPattern(bgr, width_, height_, next_index_++);
  return GrabStatus::kOk;
}

std::string PatternSource::describe() const {
  return "pattern " + std::to_string(width_) + "x" + std::to_string(height_) + "@" +
         std::to_string(static_cast<int>(fps_));
}

}  // namespace drift::vision
