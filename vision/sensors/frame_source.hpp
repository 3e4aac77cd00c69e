#pragma once
// A source of BGR frames: a V4L2 device, a video file, a GStreamer pipeline, an RTSP stream
// (OpenCvSource) or a synthetic test pattern (PatternSource). Driven by one CameraCapture
// thread: open() -> grab()... -> close(), then open() again after a fault. Not thread-safe.

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>

#include "base/result.hpp"
#include "vision/sensors/camera_config.hpp"

namespace drift::vision {

enum class GrabStatus : uint8_t {
  kOk,     // `bgr` holds a new frame
  kEnd,    // a file source reached its end (or could not decode further)
  kError,  // no frame: the device or stream failed; the capture closes and reopens it
};

const char* toString(GrabStatus s);

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  // Opens (or reopens) the source; the error names the device/path/pipeline and the cause.
  virtual Result<void> open() = 0;
  // Blocks until the next frame is decoded into `bgr` (reusing its buffer when the size is
  // unchanged). Valid only after a successful open().
  virtual GrabStatus grab(cv::Mat& bgr) = 0;
  virtual void close() = 0;
  // What is open, and for a device what format it actually delivers (after open()).
  virtual std::string describe() const = 0;
  // The rate CameraCapture paces grab() at with absolute deadlines, for sources that would
  // otherwise deliver as fast as they decode (files, the pattern); 0 = the source paces
  // itself (devices, live streams, GStreamer pipelines). Valid after open().
  virtual double paceFps() const = 0;
};

// OpenCvSource for v4l2/file/gstreamer/rtsp, PatternSource for pattern.
std::unique_ptr<FrameSource> makeFrameSource(const CameraConfig& cfg);

}  // namespace drift::vision
