// CameraCapture on real encoded video (MJPG in AVI written by cv::VideoWriter) and on fake
// sources: frame order and pacing, loop, a file that vanishes and comes back, backoff, prompt
// stop, counters. Timing bounds are generous: the machine is shared and noisy, and a slow
// machine must never fail these tests.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>

#include "vision/sensors/camera.hpp"
#include "tests/unit/vision/sensors/capture_fixture.hpp"

namespace drift::vision {
namespace {

using test::fileCamera;
using test::RecordingSink;
using test::TempDir;
using test::waitFor;
using test::writePatternVideo;

constexpr int kW = 160;
constexpr int kH = 120;

TEST(Capture, FileFramesInOrderStampedAndPaced) {
  TempDir dir;
  const auto path = dir.file("clip.avi");
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 25.0, 30));
  RecordingSink sink;
  CameraCapture cam(3, fileCamera(path, kW, kH), sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 30; }, 20.0)) << cam.statsJson();
  cam.stop();
  const auto recs = sink.records();
  for (size_t i = 0; i < 30; ++i) {
    EXPECT_EQ(recs[i].camera, 3U);
    EXPECT_EQ(recs[i].seq, i + 1);
    EXPECT_EQ(recs[i].index, static_cast<int64_t>(i)) << "frame " << i;
    EXPECT_EQ(recs[i].width, kW);
    EXPECT_EQ(recs[i].height, kH);
    if (i > 0) {
      EXPECT_GT(recs[i].capture_ns, recs[i - 1].capture_ns);
    }
  }
  // Paced at the file's 25 fps (40 ms): never faster (absolute deadlines), and not absurdly
  // slower on average.
  const double span_s = static_cast<double>(recs[29].capture_ns - recs[0].capture_ns) * 1e-9;
  EXPECT_GE(span_s, 29 * 0.040 * 0.9);
  EXPECT_LE(span_s / 29, 0.040 * 4);
  const auto s = cam.stats();
  EXPECT_EQ(s.state, CaptureState::kStopped);
  EXPECT_GE(s.frames, 30U);
  EXPECT_EQ(s.open_failures, 0U);
  EXPECT_EQ(s.grab_errors, 0U);
  EXPECT_EQ(s.reopens, 0U);
  EXPECT_EQ(s.source_width, kW);
  EXPECT_EQ(s.source_height, kH);
  EXPECT_EQ(s.last_capture_ns, sink.records().back().capture_ns);
  EXPECT_NE(s.source.find("clip.avi"), std::string::npos) << s.source;
  EXPECT_NE(s.source.find("MJPG"), std::string::npos) << s.source;
}

TEST(Capture, ConfiguredFpsOverridesTheFileRate) {
  TempDir dir;
  const auto path = dir.file("clip.avi");
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 100.0, 20));
  RecordingSink sink;
  auto cfg = fileCamera(path, kW, kH);
  cfg.fps = 20.0;  // 50 ms, not the file's 10 ms
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 11; }, 20.0));
  cam.stop();
  const auto recs = sink.records();
  const double span_s = static_cast<double>(recs[10].capture_ns - recs[0].capture_ns) * 1e-9;
  EXPECT_GE(span_s, 10 * 0.050 * 0.9);
}

TEST(Capture, LoopRestartsAtTheEnd) {
  TempDir dir;
  const auto path = dir.file("loop.avi");
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 50.0, 10));
  RecordingSink sink;
  CameraCapture cam(0, fileCamera(path, kW, kH, /*loop=*/true), sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 35; }, 30.0)) << cam.statsJson();
  cam.stop();
  const auto recs = sink.records();
  for (size_t i = 0; i < recs.size(); ++i) {
    ASSERT_EQ(recs[i].index, static_cast<int64_t>(i % 10)) << "frame " << i;
    ASSERT_EQ(recs[i].seq, i + 1);  // frame_seq keeps counting across loops
  }
  // The restarts stay on the 50 fps schedule (no early frame at the start of a pass).
  const double span_s = static_cast<double>(recs[34].capture_ns - recs[0].capture_ns) * 1e-9;
  EXPECT_GE(span_s, 34 * 0.020 * 0.9);
  for (size_t i = 10; i < 35; i += 10) {
    EXPECT_GE(static_cast<double>(recs[i].capture_ns - recs[i - 1].capture_ns) * 1e-9, 0.020 * 0.5)
        << "first frame of pass " << i / 10;
  }
  const auto s = cam.stats();
  EXPECT_GE(s.file_ends, 3U);
  EXPECT_EQ(s.reopens, 0U);  // a loop restart is not a fault
  EXPECT_EQ(s.open_failures, 0U);
  EXPECT_EQ(s.grab_errors, 0U);
}

TEST(Capture, FileDeletedThenRestored) {
  TempDir dir;
  const auto path = dir.file("cam.avi");
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 50.0, 10));
  RecordingSink sink;
  CameraCapture cam(0, fileCamera(path, kW, kH, true), sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 5; }, 20.0));

  std::filesystem::remove(path);
  // The open file plays to its end, then the loop's reopen fails: open_failures counts it.
  ASSERT_TRUE(waitFor([&] { return cam.stats().open_failures >= 1; }, 20.0)) << cam.statsJson();
  auto s = cam.stats();
  EXPECT_EQ(s.state, CaptureState::kReopening);
  EXPECT_NE(s.last_error.find("cam.avi"), std::string::npos) << s.last_error;
  EXPECT_NE(s.last_error.find("No such file"), std::string::npos) << s.last_error;
  const size_t frames_when_gone = sink.size();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(sink.size(), frames_when_gone) << "no frames while the file is gone";
  EXPECT_GE(cam.stats().open_failures, 2U) << "still retrying (backoff <= 0.2 s)";

  // Restored, with other frame indices: the capture reopens it and frames flow again.
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 50.0, 10, /*first=*/100));
  ASSERT_TRUE(waitFor([&] { return sink.size() >= frames_when_gone + 5; }, 20.0))
      << cam.statsJson();
  s = cam.stats();
  EXPECT_EQ(s.reopens, 1U);
  EXPECT_EQ(s.state, CaptureState::kRunning);
  cam.stop();
  const auto recs = sink.records();
  EXPECT_GE(recs[frames_when_gone].index, 100);
  for (size_t i = 1; i < recs.size(); ++i)
    ASSERT_GT(recs[i].capture_ns, recs[i - 1].capture_ns);
}

TEST(Capture, NoLoopFileIsReopenedAfterBackoff) {
  TempDir dir;
  const auto path = dir.file("once.avi");
  ASSERT_TRUE(writePatternVideo(path, kW, kH, 50.0, 5));
  RecordingSink sink;
  auto cfg = fileCamera(path, kW, kH, /*loop=*/false);
  cfg.reopen.initial_backoff_s = 0.15;
  cfg.reopen.max_backoff_s = 0.15;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 8; }, 20.0)) << cam.statsJson();
  cam.stop();
  const auto s = cam.stats();
  EXPECT_GE(s.file_ends, 1U);
  EXPECT_GE(s.reopens, 1U);
  EXPECT_NE(s.last_error.find("loop: false"), std::string::npos) << s.last_error;
  const auto recs = sink.records();
  // Frames 0..4, then (after at least the backoff) 0..4 again.
  ASSERT_EQ(recs[4].index, 4);
  ASSERT_EQ(recs[5].index, 0);
  EXPECT_GE(static_cast<double>(recs[5].capture_ns - recs[4].capture_ns) * 1e-9, 0.15 * 0.9);
}

TEST(Capture, MissingFileBacksOffWithoutSpinning) {
  TempDir dir;
  RecordingSink sink;
  auto cfg = fileCamera(dir.file("absent.avi"), kW, kH);
  cfg.reopen.initial_backoff_s = 0.02;
  cfg.reopen.max_backoff_s = 0.16;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  cam.stop();
  const auto s = cam.stats();
  // 0.02 + 0.04 + 0.08 + 0.16 + 0.16 ... : about 7 tries in 0.8 s; a spin would make thousands.
  EXPECT_GE(s.open_failures, 2U);
  EXPECT_LE(s.open_failures, 12U);
  EXPECT_EQ(s.frames, 0U);
  EXPECT_EQ(s.reopens, 0U);
  EXPECT_EQ(sink.size(), 0U);
}

TEST(Capture, StopIsPromptDuringABackoffWait) {
  TempDir dir;
  RecordingSink sink;
  auto cfg = fileCamera(dir.file("absent.avi"), kW, kH);
  cfg.reopen.initial_backoff_s = 30.0;
  cfg.reopen.max_backoff_s = 30.0;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return cam.stats().open_failures >= 1; }, 10.0));
  const auto t0 = std::chrono::steady_clock::now();
  cam.stop();
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(dt, 2.0);  // instead of 30 s
  EXPECT_EQ(cam.stats().state, CaptureState::kStopped);
  EXPECT_FALSE(cam.running());
}

TEST(Capture, StopIsPromptDuringPacing) {
  // A 0.5 fps pattern: the capture thread sleeps ~2 s between frames.
  CameraConfig cfg;
  cfg.name = "slow";
  cfg.source.type = SourceType::kPattern;
  cfg.width = 64;
  cfg.height = 48;
  cfg.fps = 0.5;
  RecordingSink sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 1; }, 10.0));
  const auto t0 = std::chrono::steady_clock::now();
  cam.stop();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(Capture, NoBurstAfterAStall) {
  // A sink that stalls 300 ms on the 5th frame of a 50 fps pattern: afterwards the schedule
  // restarts from now, so frames keep their 20 ms spacing instead of catching up in a burst.
  CameraConfig cfg;
  cfg.name = "stall";
  cfg.source.type = SourceType::kPattern;
  cfg.width = 64;
  cfg.height = 48;
  cfg.fps = 50.0;
  cfg.preprocess.width = 64;
  cfg.preprocess.height = 48;
  struct Sink : RecordingSink {
    void onFrame(const CapturedFrame& f) override {
      RecordingSink::onFrame(f);
      if (f.frame_seq == 5) std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  } sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 12; }, 20.0));
  cam.stop();
  const auto recs = sink.records();
  // Frames 6..12 after the stall: a catch-up burst would deliver the ~15 missed deadlines
  // back to back (sub-millisecond spacing).
  for (size_t i = 6; i < 12; ++i) {
    EXPECT_GE(static_cast<double>(recs[i].capture_ns - recs[i - 1].capture_ns) * 1e-9, 0.020 * 0.5)
        << "frame " << i;
  }
}

TEST(Capture, PatternSourceThroughTheCapture) {
  CameraConfig cfg;
  cfg.name = "pat";
  cfg.source.type = SourceType::kPattern;
  cfg.width = 320;
  cfg.height = 240;
  cfg.fps = 100.0;
  cfg.preprocess.width = 320;
  cfg.preprocess.height = 240;
  RecordingSink sink;
  CameraCapture cam(1, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.size() >= 20; }, 20.0));
  cam.stop();
  const auto recs = sink.records();
  for (size_t i = 0; i < recs.size(); ++i)
    ASSERT_EQ(recs[i].index, static_cast<int64_t>(i));
  EXPECT_GE(static_cast<double>(recs[19].capture_ns - recs[0].capture_ns) * 1e-9, 19 * 0.010 * 0.9);
  EXPECT_NE(cam.stats().source.find("pattern 320x240"), std::string::npos);
}

TEST(Capture, LetterboxedOutputReachesTheSink) {
  CameraConfig cfg;
  cfg.name = "lb";
  cfg.source.type = SourceType::kPattern;
  cfg.width = 640;
  cfg.height = 480;
  cfg.fps = 200.0;
  cfg.preprocess.pad_value = 9;  // 224x224 letterbox: content 224x168 at rows 28..195
  struct Sink : FrameSink {
    std::atomic<int> frames{0};
    std::atomic<bool> ok{true};
    void onFrame(const CapturedFrame& f) override {
      if (f.width != 224 || f.height != 224 || f.rgb.size() != 224U * 224U * 3U) ok = false;
      if (f.rgb[0] != 9 || f.rgb[f.rgb.size() - 1] != 9) ok = false;  // pad rows
      frames.fetch_add(1);
    }
  } sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return sink.frames.load() >= 5; }, 20.0));
  cam.stop();
  EXPECT_TRUE(sink.ok.load());
}

// A source that opens, delivers `good` frames, then fails every grab (a camera unplugged
// mid-stream), optionally by throwing.
class FailingSource : public FrameSource {
 public:
  FailingSource(int good, bool throws) : good_(good), throws_(throws) {}
  Result<void> open() override {
    opens.fetch_add(1);
    left_ = good_;
    return {};
  }
  GrabStatus grab(cv::Mat& bgr) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (left_-- > 0) {
      drawTestPattern(bgr, 64, 48, 0);
      return GrabStatus::kOk;
    }
    if (throws_) throw std::runtime_error("device exploded");
    return GrabStatus::kError;
  }
  void close() override {}
  std::string describe() const override { return "failing"; }
  double paceFps() const override { return 0.0; }
  std::atomic<int> opens{0};

 private:
  int good_;
  bool throws_;
  int left_ = 0;
};

TEST(Capture, GrabErrorsReopenWithBackoff) {
  for (const bool throws : {false, true}) {
    CameraConfig cfg;
    cfg.name = "flaky";
    cfg.preprocess.width = 64;
    cfg.preprocess.height = 48;
    cfg.reopen.initial_backoff_s = 0.05;
    cfg.reopen.max_backoff_s = 0.05;
    auto src = std::make_unique<FailingSource>(3, throws);
    auto* raw = src.get();
    RecordingSink sink;
    CameraCapture cam(0, cfg, std::move(src), sink);
    ASSERT_TRUE(cam.start().ok());
    ASSERT_TRUE(waitFor([&] { return cam.stats().reopens >= 3; }, 20.0)) << cam.statsJson();
    cam.stop();
    const auto s = cam.stats();
    EXPECT_GE(s.grab_errors, 3U);
    // Three good frames per open (the last open may have been stopped early).
    const auto opens = static_cast<uint64_t>(raw->opens.load());
    EXPECT_LE(s.frames, 3 * opens);
    EXPECT_GE(s.frames, 3 * (opens - 1));
    EXPECT_EQ(s.open_failures, 0U);
    EXPECT_NE(s.last_error.find(throws ? "device exploded" : "grab failed"), std::string::npos)
        << s.last_error;
    const std::string j = cam.statsJson();
    for (const char* key : {"\"name\":\"flaky\"", "\"state\":\"stopped\"",
                            "\"frames\":", "\"grab_errors\":", "\"file_ends\":0", "\"reopens\":",
                            "\"open_failures\":0", "\"last_capture_ns\":", "\"last_error\":"})
      EXPECT_NE(j.find(key), std::string::npos) << key << " in " << j;
  }
}

TEST(Capture, StartTwiceAndStopTwice) {
  CameraConfig cfg;
  cfg.name = "p";
  cfg.source.type = SourceType::kPattern;
  cfg.width = 64;
  cfg.height = 48;
  cfg.fps = 50;
  RecordingSink sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  EXPECT_FALSE(cam.start().ok());
  cam.stop();
  cam.stop();
  const auto n = sink.size();
  ASSERT_TRUE(cam.start().ok());  // restartable
  ASSERT_TRUE(waitFor([&] { return sink.size() > n; }, 10.0));
  cam.stop();
}

}  // namespace
}  // namespace drift::vision
