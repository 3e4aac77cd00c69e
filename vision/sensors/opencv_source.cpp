#include "vision/sensors/opencv_source.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "vision/sensors/pattern_source.hpp"

namespace drift::vision {

const char* toString(GrabStatus s) {
  switch (s) {
    case GrabStatus::kOk:
      return "ok";
    case GrabStatus::kEnd:
      return "end";
    case GrabStatus::kError:
      return "error";
  }
  return "?";
}

std::unique_ptr<FrameSource> makeFrameSource(const CameraConfig& cfg) {
  if (cfg.source.type == SourceType::kPattern) return std::make_unique<PatternSource>(cfg);
  return std::make_unique<OpenCvSource>(cfg);
}

namespace {

std::string fourccToString(double v) {
  const auto f = static_cast<uint32_t>(v);
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const auto c = static_cast<char>((f >> (8 * i)) & 0xFF);
    s += (c >= 32 && c < 127) ? c : '?';
  }
  return f == 0 ? std::string() : s;
}

std::string fmt(int w, int h, double fps, const std::string& fourcc) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%dx%d@%.3g%s%s", w, h, fps, fourcc.empty() ? "" : " ",
                fourcc.c_str());
  return buf;
}

}  // namespace

std::string redactUrl(const std::string& url) {
  const auto scheme = url.find("://");
  if (scheme == std::string::npos) return url;
  const auto host = scheme + 3;
  const auto at = url.find('@', host);
  const auto slash = url.find('/', host);
  if (at == std::string::npos || (slash != std::string::npos && at > slash)) return url;
  return url.substr(0, host) + "***@" + url.substr(at + 1);
}

OpenCvSource::OpenCvSource(CameraConfig cfg) : cfg_(std::move(cfg)) {}

OpenCvSource::~OpenCvSource() {
  close();
}

void OpenCvSource::readBack() {
  actual_w_ = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH));
  actual_h_ = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT));
  actual_fps_ = cap_.get(cv::CAP_PROP_FPS);
  if (!std::isfinite(actual_fps_) || actual_fps_ < 0) actual_fps_ = 0.0;
  actual_fourcc_ = fourccToString(cap_.get(cv::CAP_PROP_FOURCC));
}

Result<void> OpenCvSource::open() {
  close();
  try {
    switch (cfg_.source.type) {
      case SourceType::kV4l2:
        return openDevice();
      case SourceType::kFile:
        return openFile();
      case SourceType::kGstreamer:
        return openPipeline();
      case SourceType::kRtsp:
        return openStream();
      case SourceType::kPattern:
        break;
    }
  } catch (const cv::Exception& e) {
    cap_.release();
    return makeError("camera '" + cfg_.name + "': OpenCV: " + e.what());
  }
  return makeError("camera '" + cfg_.name + "': not an OpenCV source");
}

Result<void> OpenCvSource::openDevice() {
  const auto& dev = cfg_.source.device;
  if (::access(dev.c_str(), R_OK | W_OK) != 0) {
    return errnoError("camera '" + cfg_.name + "': v4l2 device " + dev);
  }
  if (!cap_.open(dev, cv::CAP_V4L2)) {
    return makeError("camera '" + cfg_.name + "': OpenCV's V4L2 backend cannot open " + dev);
  }
  // FOURCC first: the sizes and rates a device offers depend on the pixel format.
  if (cfg_.pixel_format.size() == 4) {
    const auto& f = cfg_.pixel_format;
    cap_.set(cv::CAP_PROP_FOURCC, cv::VideoWriter::fourcc(f[0], f[1], f[2], f[3]));
  }
  if (cfg_.width > 0) {
    cap_.set(cv::CAP_PROP_FRAME_WIDTH, cfg_.width);
    cap_.set(cv::CAP_PROP_FRAME_HEIGHT, cfg_.height);
  }
  if (cfg_.fps > 0) cap_.set(cv::CAP_PROP_FPS, cfg_.fps);
  readBack();
  pace_fps_ = 0.0;  // the device delivers at its own rate
  description_ = "v4l2 " + dev + ": asked " +
                 fmt(cfg_.width, cfg_.height, cfg_.fps, cfg_.pixel_format) + ", got " +
                 fmt(actual_w_, actual_h_, actual_fps_, actual_fourcc_);
  return {};
}

Result<void> OpenCvSource::openFile() {
  const auto& path = cfg_.source.path;
  if (::access(path.c_str(), R_OK) != 0) {
    return errnoError("camera '" + cfg_.name + "': video file " + path);
  }
  if (!cap_.open(path, cv::CAP_FFMPEG)) {
    return makeError("camera '" + cfg_.name + "': FFmpeg cannot open video file " + path);
  }
  readBack();
  const char* rate_from = "configured";
  pace_fps_ = cfg_.fps;
  if (pace_fps_ <= 0) {
    pace_fps_ = actual_fps_;
    rate_from = "the file's";
  }
  if (!(pace_fps_ > 0 && pace_fps_ <= 1000)) {
    pace_fps_ = 30.0;
    rate_from = "default (the file gives no rate)";
  }
  const auto frames = static_cast<long>(cap_.get(cv::CAP_PROP_FRAME_COUNT));
  char buf[128];
  std::snprintf(buf, sizeof buf, ", %ld frames, paced at %.3g fps (%s)", frames, pace_fps_,
                rate_from);
  description_ = "file " + path + ": " + fmt(actual_w_, actual_h_, actual_fps_, actual_fourcc_) +
                 buf + (cfg_.source.loop ? ", loop" : "");
  return {};
}

Result<void> OpenCvSource::openPipeline() {
  if (!cap_.open(cfg_.source.pipeline, cv::CAP_GSTREAMER)) {
    return makeError("camera '" + cfg_.name +
                     "': OpenCV's GStreamer backend cannot start the pipeline '" +
                     cfg_.source.pipeline + "' (missing plugin or element?)");
  }
  readBack();
  pace_fps_ = 0.0;
  description_ = "gstreamer '" + cfg_.source.pipeline +
                 "': " + fmt(actual_w_, actual_h_, actual_fps_, actual_fourcc_);
  return {};
}

Result<void> OpenCvSource::openStream() {
  const std::vector<int> params{cv::CAP_PROP_OPEN_TIMEOUT_MSEC, kStreamTimeoutMs,
                                cv::CAP_PROP_READ_TIMEOUT_MSEC, kStreamTimeoutMs};
  if (!cap_.open(cfg_.source.url, cv::CAP_FFMPEG, params)) {
    return makeError("camera '" + cfg_.name + "': FFmpeg cannot open stream " +
                     redactUrl(cfg_.source.url) + " (within " +
                     std::to_string(kStreamTimeoutMs / 1000) + " s)");
  }
  readBack();
  pace_fps_ = 0.0;
  description_ = "rtsp " + redactUrl(cfg_.source.url) + ": " +
                 fmt(actual_w_, actual_h_, actual_fps_, actual_fourcc_);
  return {};
}

GrabStatus OpenCvSource::grab(cv::Mat& bgr) {
  if (!cap_.isOpened()) return GrabStatus::kError;
  if (!cap_.read(bgr) || bgr.empty()) {
    return cfg_.source.type == SourceType::kFile ? GrabStatus::kEnd : GrabStatus::kError;
  }
  return GrabStatus::kOk;
}

void OpenCvSource::close() {
  if (cap_.isOpened()) cap_.release();
}

}  // namespace drift::vision
