// The OpenCV backends that need something this machine may not have: a V4L2 device, the
// GStreamer plugins, an RTSP server. Each test runs when its prerequisite exists and skips
// with a message naming what is missing otherwise. The failure paths (device absent, stream
// unreachable) run everywhere.

#include <gtest/gtest.h>

#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <filesystem>

#include "vision/sensors/opencv_source.hpp"
#include "tests/unit/vision/sensors/capture_fixture.hpp"

namespace drift::vision {
namespace {

using test::RecordingSink;
using test::waitFor;

std::string firstVideoDevice() {
  std::error_code ec;
  std::vector<std::string> devs;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const auto name = e.path().filename().string();
    if (name.rfind("video", 0) == 0) devs.push_back(e.path().string());
  }
  std::sort(devs.begin(), devs.end());
  return devs.empty() ? "" : devs.front();
}

TEST(Backends, V4l2Device) {
  const std::string dev = firstVideoDevice();
  if (dev.empty()) {
    GTEST_SKIP() << "no /dev/video* on this machine: the V4L2 capture path is untested here "
                    "(docs/cameras.md#testing-on-a-robot-pc)";
  }
  CameraConfig cfg;
  cfg.name = "v4l2";
  cfg.source.type = SourceType::kV4l2;
  cfg.source.device = dev;
  cfg.width = 640;
  cfg.height = 480;
  cfg.fps = 30;
  RecordingSink sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  const bool got = waitFor([&] { return sink.size() >= 10; }, 10.0);
  cam.stop();
  ASSERT_TRUE(got) << dev << ": " << cam.statsJson();
  const auto recs = sink.records();
  for (size_t i = 1; i < recs.size(); ++i)
    EXPECT_GT(recs[i].capture_ns, recs[i - 1].capture_ns);
  std::printf("%s: %s\n", dev.c_str(), cam.stats().source.c_str());
}

TEST(Backends, AbsentV4l2DeviceIsAnOpenFailure) {
  CameraConfig cfg;
  cfg.name = "gone";
  cfg.source.type = SourceType::kV4l2;
  cfg.source.device = "/dev/video-drift-test-absent";
  OpenCvSource src(cfg);
  const auto r = src.open();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/dev/video-drift-test-absent"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("No such file"), std::string::npos) << r.error();
  cv::Mat m;
  EXPECT_EQ(src.grab(m), GrabStatus::kError);
}

// "videotestsrc ! videoconvert ! appsink" needs OpenCV's GStreamer backend and the
// gstreamer1.0-plugins-base elements (videotestsrc, videoconvert, appsink).
const char* kTestPipeline =
    "videotestsrc num-buffers=40 ! video/x-raw,width=160,height=120,framerate=30/1 ! "
    "videoconvert ! video/x-raw,format=BGR ! appsink";

TEST(Backends, GStreamerPipeline) {
  if (!cv::videoio_registry::hasBackend(cv::CAP_GSTREAMER)) {
    GTEST_SKIP() << "this OpenCV has no GStreamer backend (libopencv-videoio built without it)";
  }
  {
    cv::VideoCapture probe(kTestPipeline, cv::CAP_GSTREAMER);
    if (!probe.isOpened()) {
      GTEST_SKIP() << "OpenCV's GStreamer backend cannot start '" << kTestPipeline
                   << "': the elements videotestsrc / videoconvert / appsink are missing "
                      "(Debian package gstreamer1.0-plugins-base)";
    }
  }
  CameraConfig cfg;
  cfg.name = "gst";
  cfg.source.type = SourceType::kGstreamer;
  cfg.source.pipeline = kTestPipeline;
  cfg.preprocess.width = 160;
  cfg.preprocess.height = 120;
  RecordingSink sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  const bool got = waitFor([&] { return sink.size() >= 20; }, 20.0);
  cam.stop();
  ASSERT_TRUE(got) << cam.statsJson();
  EXPECT_NE(cam.stats().source.find("160x120"), std::string::npos) << cam.stats().source;
}

TEST(Backends, BrokenGStreamerPipelineIsAnOpenFailure) {
  if (!cv::videoio_registry::hasBackend(cv::CAP_GSTREAMER)) {
    GTEST_SKIP() << "this OpenCV has no GStreamer backend";
  }
  CameraConfig cfg;
  cfg.name = "gst";
  cfg.source.type = SourceType::kGstreamer;
  cfg.source.pipeline = "drift-no-such-element ! appsink";
  OpenCvSource src(cfg);
  const auto r = src.open();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("drift-no-such-element"), std::string::npos) << r.error();
}

TEST(Backends, UnreachableRtspStreamIsAnOpenFailure) {
  // No RTSP server here: only the failure path. Port 1 on loopback refuses at once.
  CameraConfig cfg;
  cfg.name = "ip";
  cfg.source.type = SourceType::kRtsp;
  cfg.source.url = "rtsp://127.0.0.1:1/none";
  cfg.reopen.initial_backoff_s = 0.05;
  RecordingSink sink;
  CameraCapture cam(0, cfg, sink);
  ASSERT_TRUE(cam.start().ok());
  ASSERT_TRUE(waitFor([&] { return cam.stats().open_failures >= 1; }, 30.0)) << cam.statsJson();
  cam.stop();
  const auto s = cam.stats();
  EXPECT_EQ(s.frames, 0U);
  EXPECT_NE(s.last_error.find("rtsp://127.0.0.1:1/none"), std::string::npos) << s.last_error;
}

TEST(Backends, CredentialsInUrlsAreRedacted) {
  EXPECT_EQ(redactUrl("rtsp://admin:secret@10.0.0.5:554/live"), "rtsp://***@10.0.0.5:554/live");
  EXPECT_EQ(redactUrl("rtsp://10.0.0.5/a@b"), "rtsp://10.0.0.5/a@b");
  EXPECT_EQ(redactUrl("rtsp://cam"), "rtsp://cam");
  CameraConfig cfg;
  cfg.name = "ip";
  cfg.source.type = SourceType::kRtsp;
  cfg.source.url = "rtsp://admin:secret@127.0.0.1:1/none";
  OpenCvSource src(cfg);
  const auto r = src.open();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().find("secret"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("rtsp://***@127.0.0.1:1/none"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace drift::vision
