#pragma once
// cv::VideoCapture behind the FrameSource interface (docs/cameras.md#sources).
//   v4l2:      CAP_V4L2 on the device path; pixel_format (FOURCC), width, height, fps are set
//              on the device, then read back: describe() says what the device gave.
//   file:      CAP_FFMPEG; paced at `fps` if configured, else the file's own rate.
//   gstreamer: CAP_GSTREAMER with the pipeline string (must end in an appsink).
//   rtsp:      CAP_FFMPEG with 5 s open and read timeouts.

#include <opencv2/videoio.hpp>

#include "vision/sensors/frame_source.hpp"

namespace drift::vision {

// `url` with any user:password replaced by *** (errors and stats end up in logs/telemetry).
std::string redactUrl(const std::string& url);

class OpenCvSource final : public FrameSource {
 public:
  explicit OpenCvSource(CameraConfig cfg);
  ~OpenCvSource() override;

  Result<void> open() override;
  GrabStatus grab(cv::Mat& bgr) override;
  void close() override;
  std::string describe() const override { return description_; }
  double paceFps() const override { return pace_fps_; }

  // The format the source delivers, read back after open() (0 if the backend does not say).
  int actualWidth() const { return actual_w_; }
  int actualHeight() const { return actual_h_; }
  double actualFps() const { return actual_fps_; }
  std::string actualFourcc() const { return actual_fourcc_; }

  static constexpr int kStreamTimeoutMs = 5000;  // rtsp open/read timeout

 private:
  Result<void> openDevice();
  Result<void> openFile();
  Result<void> openPipeline();
  Result<void> openStream();
  void readBack();

  CameraConfig cfg_;
  cv::VideoCapture cap_;
  std::string description_;
  double pace_fps_ = 0.0;
  int actual_w_ = 0;
  int actual_h_ = 0;
  double actual_fps_ = 0.0;
  std::string actual_fourcc_;
};

}  // namespace drift::vision
