#pragma once
// Shared by the sensors tests: a temporary folder, real MJPG-in-AVI files written with
// cv::VideoWriter (the frame index drawn into each frame as the test pattern's blocks), and a
// sink that records what CameraCapture delivered.

#include <gtest/gtest.h>
#include <stdlib.h>

#include <opencv2/videoio.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vision/sensors/camera.hpp"
#include "vision/sensors/pattern_source.hpp"

namespace drift::vision::test {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "drift-sensors-XXXXXX").string();
    if (mkdtemp(tmpl.data()) != nullptr) path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Writes `frames` pattern frames (indices first, first + 1, ...) as MJPG in AVI. Written to a
// temporary name and renamed, so a capture never opens a half-written file.
inline bool writePatternVideo(const std::string& path, int w, int h, double fps, int frames,
                              uint64_t first = 0) {
  const std::string tmp = path + ".part.avi";
  {
    cv::VideoWriter wr(tmp, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(w, h));
    if (!wr.isOpened()) return false;
    cv::Mat img;
    for (int i = 0; i < frames; ++i) {
      drawTestPattern(img, w, h, first + static_cast<uint64_t>(i));
      wr.write(img);
    }
  }
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

struct Record {
  uint32_t camera;
  uint64_t seq;
  int64_t capture_ns;
  int64_t index;  // decoded from the pixels, -1 if unreadable
  int width;
  int height;
};

class RecordingSink : public FrameSink {
 public:
  void onFrame(const CapturedFrame& f) override {
    const cv::Mat img(f.height, f.width, CV_8UC3, const_cast<uint8_t*>(f.rgb.data()));
    const Record r{f.camera, f.frame_seq, f.capture_ns, decodeFrameIndex(img), f.width, f.height};
    std::lock_guard lk(m_);
    recs_.push_back(r);
  }
  std::vector<Record> records() const {
    std::lock_guard lk(m_);
    return recs_;
  }
  size_t size() const {
    std::lock_guard lk(m_);
    return recs_.size();
  }

 private:
  mutable std::mutex m_;
  std::vector<Record> recs_;
};

// Polls `pred` every 5 ms for up to timeout_s; generous timeouts, the machine may be loaded.
inline bool waitFor(const std::function<bool()>& pred, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

// A file camera at the video's own size (stretch to the same size = pixels unchanged in
// geometry, so the index decodes from the RGB output).
inline CameraConfig fileCamera(const std::string& path, int w, int h, bool loop = true) {
  CameraConfig c;
  c.name = "file";
  c.source.type = SourceType::kFile;
  c.source.path = path;
  c.source.loop = loop;
  c.preprocess.width = w;
  c.preprocess.height = h;
  c.preprocess.resize = ResizeMode::kStretch;
  c.reopen.initial_backoff_s = 0.05;
  c.reopen.max_backoff_s = 0.2;
  return c;
}

}  // namespace drift::vision::test
