#pragma once
// `cameras:` — the camera list of a config file (docs/cameras.md), parsed by
// config::loadConfig() (empty if the key is absent; at most kMaxCameras, unique names). Strict:
// unknown keys, bad types and out-of-range values are errors naming file:line:col and the key path.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace drift::config {

inline constexpr size_t kMaxCameras = 8;
inline constexpr size_t kMaxCameraNameLength = 31;  // fits a 32-byte field with its NUL

enum class CameraSourceType : uint8_t { kV4l2, kFile, kGstreamer, kRtsp, kPattern };
enum class ResizeMode : uint8_t { kLetterbox, kCrop, kStretch };

const char* toString(CameraSourceType t);
const char* toString(ResizeMode m);

struct CameraSourceConfig {
  CameraSourceType type = CameraSourceType::kPattern;
  std::string device;    // v4l2: /dev/videoN
  std::string path;      // file: absolute (resolved against the config file's folder)
  bool loop = true;      // file: at its end, reopen it from the start
  std::string pipeline;  // gstreamer: a pipeline string that ends in an appsink
  std::string url;       // rtsp: rtsp://host[:port]/path
};

// Output of the Preprocessor: width x height x 3 u8 (HWC), and the constants that
// normalizeChw() uses to make the float CHW tensor of the built-in encoder.
struct CameraPreprocessConfig {
  int width = 224;
  int height = 224;
  ResizeMode resize = ResizeMode::kLetterbox;
  uint8_t pad_value = 0;  // letterbox border, every channel
  bool rgb = true;        // false keeps OpenCV's BGR channel order
  std::array<float, 3> mean{0.0F, 0.0F, 0.0F};
  std::array<float, 3> std{1.0F, 1.0F, 1.0F};
};

struct CameraReopenConfig {
  double initial_backoff_s = 0.1;  // first wait after a fault; doubled per failed open
  double max_backoff_s = 2.0;
};

struct CameraConfig {
  std::string name;
  CameraSourceConfig source;
  // Requested capture format; 0 = whatever the source gives. For a v4l2 device these are set
  // on the device (it may pick something else; the capture reports what it got). For a file,
  // fps > 0 overrides the file's own rate for pacing. A pattern source defaults to 640x480@30.
  int width = 0;
  int height = 0;
  double fps = 0.0;
  std::string pixel_format;  // v4l2 only: FOURCC such as MJPG or YUYV; empty = device default
  CameraPreprocessConfig preprocess;
  CameraReopenConfig reopen;
  // The inference worker does not start a request on a frame older than this (parsed and
  // exposed here; enforced by the worker).
  double max_staleness_s = 0.2;
};

}  // namespace drift::config
