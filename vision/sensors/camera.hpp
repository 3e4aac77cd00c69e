#pragma once
// CameraCapture: one non-RT thread per camera that opens its FrameSource, grabs, stamps,
// preprocesses and hands each frame to a FrameSink; reopens the source with exponential
// backoff after a fault (docs/cameras.md).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "base/result.hpp"
#include "vision/sensors/camera_config.hpp"
#include "vision/sensors/frame_source.hpp"
#include "vision/sensors/preprocess.hpp"

namespace drift::vision {

// One preprocessed frame. Valid only during FrameSink::onFrame (the buffer is reused).
struct CapturedFrame {
  uint32_t camera = 0;           // index of the camera in the `cameras:` list
  uint64_t frame_seq = 0;        // 1, 2, ... per camera, across reopens (0 = never a frame)
  int64_t capture_ns = 0;        // CLOCK_MONOTONIC read right after the source's grab() returned
  std::span<const uint8_t> rgb;  // [height, width, 3] u8, RGB (BGR if preprocess.rgb: false)
  int width = 0;                 // preprocess.width
  int height = 0;                // preprocess.height
};

// Receives frames on the camera's capture thread (one call at a time per camera; several
// cameras call concurrently from their own threads). Must not throw; should return quickly —
// the next grab waits for it.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // Right after a grab returned and was stamped (before preprocessing): a sink that pairs
  // frames with other state samples it here, at the capture instant. Must not throw.
  virtual void onGrabbed(uint32_t camera, int64_t capture_ns) {
    (void)camera;
    (void)capture_ns;
  }
  virtual void onFrame(const CapturedFrame& frame) = 0;
};

enum class CaptureState : uint8_t { kStopped, kRunning, kReopening };
const char* toString(CaptureState s);

struct CaptureStats {
  uint64_t frames = 0;         // frames delivered to the sink
  uint64_t grab_errors = 0;    // grab() kError, or a frame preprocessing rejected
  uint64_t file_ends = 0;      // a file source reached its end (looped or not)
  uint64_t reopens = 0;        // successful opens after a fault (not loop restarts)
  uint64_t open_failures = 0;  // failed open() calls (first open included)
  int64_t last_capture_ns = 0;
  int source_width = 0;  // size of the last raw frame
  int source_height = 0;
  CaptureState state = CaptureState::kStopped;
  std::string last_error;  // most recent fault, "" if none
  std::string source;      // FrameSource::describe() of the last successful open
};

// Thread contract: the constructor, start(), stop(), running() and the destructor are called
// by one owner thread; stats()/statsJson() from any thread; the source, preprocessor and sink are
// used by the capture thread only.
class CameraCapture {
 public:
  // `camera` is the index reported in CapturedFrame::camera. The source is made from cfg.
  CameraCapture(uint32_t camera, CameraConfig cfg, FrameSink& sink);
  // With a given source (tests, or a source type made elsewhere).
  CameraCapture(uint32_t camera, CameraConfig cfg, std::unique_ptr<FrameSource> source,
                FrameSink& sink);
  ~CameraCapture();  // stops
  CameraCapture(const CameraCapture&) = delete;
  CameraCapture& operator=(const CameraCapture&) = delete;

  // Starts the capture thread. The source is opened on that thread: a source that is not
  // there yet is not an error here, it is retried with backoff (open_failures counts it).
  Result<void> start();
  // Wakes the thread from any pacing or backoff wait and joins it; the source is closed. A
  // grab() in progress finishes first (a device read, or up to 5 s for an RTSP open/read).
  void stop();
  bool running() const { return thread_.joinable(); }

  CaptureStats stats() const;
  // {"name":"front","state":"running","frames":12,...} (one flat object).
  std::string statsJson() const;
  const CameraConfig& config() const { return cfg_; }

 private:
  void run();
  // Waits until `deadline` (CLOCK_MONOTONIC ns) or stop(); false if stop was requested.
  bool waitUntil(int64_t deadline_ns);
  void fault(const std::string& why);
  void setError(const std::string& e);

  const uint32_t camera_;
  const CameraConfig cfg_;
  std::unique_ptr<FrameSource> source_;
  FrameSink& sink_;
  Preprocessor pre_;
  std::vector<uint8_t> rgb_;  // preprocess output, sized at construction
  cv::Mat bgr_;               // decoded frame, reused

  std::thread thread_;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool stop_requested_ = false;  // guarded by wake_mutex_

  // Counters: written by the capture thread, read by stats(). Relaxed: each is an
  // independent monotonic counter, no other memory is published through them.
  std::atomic<uint64_t> frames_{0};
  std::atomic<uint64_t> grab_errors_{0};
  std::atomic<uint64_t> file_ends_{0};
  std::atomic<uint64_t> reopens_{0};
  std::atomic<uint64_t> open_failures_{0};
  std::atomic<int64_t> last_capture_ns_{0};
  std::atomic<int> source_w_{0};  // relaxed: informational
  std::atomic<int> source_h_{0};
  std::atomic<CaptureState> state_{CaptureState::kStopped};  // relaxed: informational

  mutable std::mutex text_mutex_;  // guards last_error_ and source_desc_
  std::string last_error_;
  std::string source_desc_;

  // Capture-thread-only state.
  uint64_t seq_ = 0;
  double backoff_s_ = 0.0;
  bool faulted_ = false;  // the next successful open counts as a reopen
};

}  // namespace drift::vision
