// cameras: parsing — a good example with every key, defaults, and malformed inputs whose
// errors must name the key path and a line.

#include <gtest/gtest.h>

#include <string>

#include "vision/sensors/camera_config.hpp"
#include "tests/support/test_config.hpp"

namespace drift::vision {
namespace {

Result<std::vector<CameraConfig>> parse(const std::string& cameras_yaml,
                                        const std::string& file = "/robot/cfg/test.yaml") {
  auto cfg = config::parseConfig(test::smallConfigYaml() + cameras_yaml, file);
  if (!cfg) return makeError("config: " + cfg.error());
  return cfg->cameras;
}

// The error of a parse that must fail; also checks that it carries file:line:col.
std::string errorOf(const std::string& cameras_yaml) {
  auto r = parse(cameras_yaml);
  EXPECT_FALSE(r.ok()) << "expected an error for:\n" << cameras_yaml;
  if (r.ok()) return "";
  EXPECT_NE(r.error().find("test.yaml:"), std::string::npos) << r.error();
  return r.error();
}

const char* kGood = R"(
cameras:
  - name: wrist
    source: {type: v4l2, device: /dev/video2}
    width: 640
    height: 480
    fps: 30
    pixel_format: MJPG
    preprocess:
      width: 256
      height: 192
      resize: crop
      pad_value: 114
      rgb: true
      mean: [0.485, 0.456, 0.406]
      std: [0.229, 0.224, 0.225]
    reopen: {initial_backoff_s: 0.05, max_backoff_s: 1.5}
    max_staleness_s: 0.1
  - name: replay
    source: {type: file, path: videos/run1.avi, loop: false}
  - name: gst
    source: {type: gstreamer, pipeline: "videotestsrc ! videoconvert ! appsink drop=true max-buffers=1"}
  - name: ip-cam
    source: {type: rtsp, url: "rtsp://10.0.0.5:554/stream1"}
  - name: synthetic
    source: {type: pattern}
)";

TEST(CameraConfig, GoodExampleWithEveryKey) {
  auto r = parse(kGood);
  ASSERT_TRUE(r.ok()) << r.error();
  const auto& cams = r.value();
  ASSERT_EQ(cams.size(), 5U);

  const auto& w = cams[0];
  EXPECT_EQ(w.name, "wrist");
  EXPECT_EQ(w.source.type, SourceType::kV4l2);
  EXPECT_EQ(w.source.device, "/dev/video2");
  EXPECT_EQ(w.width, 640);
  EXPECT_EQ(w.height, 480);
  EXPECT_DOUBLE_EQ(w.fps, 30.0);
  EXPECT_EQ(w.pixel_format, "MJPG");
  EXPECT_EQ(w.preprocess.width, 256);
  EXPECT_EQ(w.preprocess.height, 192);
  EXPECT_EQ(w.preprocess.resize, ResizeMode::kCrop);
  EXPECT_EQ(w.preprocess.pad_value, 114);
  EXPECT_TRUE(w.preprocess.rgb);
  EXPECT_FLOAT_EQ(w.preprocess.mean[1], 0.456F);
  EXPECT_FLOAT_EQ(w.preprocess.std[2], 0.225F);
  EXPECT_DOUBLE_EQ(w.reopen.initial_backoff_s, 0.05);
  EXPECT_DOUBLE_EQ(w.reopen.max_backoff_s, 1.5);
  EXPECT_DOUBLE_EQ(w.max_staleness_s, 0.1);

  const auto& f = cams[1];
  EXPECT_EQ(f.source.type, SourceType::kFile);
  EXPECT_EQ(f.source.path, "/robot/cfg/videos/run1.avi");  // relative to the config file
  EXPECT_FALSE(f.source.loop);
  // Defaults.
  EXPECT_EQ(f.width, 0);
  EXPECT_DOUBLE_EQ(f.fps, 0.0);
  EXPECT_EQ(f.preprocess.width, 224);
  EXPECT_EQ(f.preprocess.height, 224);
  EXPECT_EQ(f.preprocess.resize, ResizeMode::kLetterbox);
  EXPECT_EQ(f.preprocess.pad_value, 0);
  EXPECT_FLOAT_EQ(f.preprocess.std[0], 1.0F);
  EXPECT_DOUBLE_EQ(f.max_staleness_s, 0.2);
  EXPECT_DOUBLE_EQ(f.reopen.initial_backoff_s, 0.1);
  EXPECT_DOUBLE_EQ(f.reopen.max_backoff_s, 2.0);

  EXPECT_EQ(cams[2].source.type, SourceType::kGstreamer);
  EXPECT_EQ(cams[3].source.type, SourceType::kRtsp);
  EXPECT_EQ(cams[3].source.url, "rtsp://10.0.0.5:554/stream1");
  EXPECT_EQ(cams[4].source.type, SourceType::kPattern);
  EXPECT_EQ(cams[4].width, 640);  // pattern defaults
  EXPECT_EQ(cams[4].height, 480);
  EXPECT_DOUBLE_EQ(cams[4].fps, 30.0);
}

TEST(CameraConfig, AbsentOrEmptyListMeansNoCameras) {
  auto none = parse("");
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_TRUE(none.value().empty());
  auto empty = parse("cameras: []\n");
  ASSERT_TRUE(empty.ok()) << empty.error();
  EXPECT_TRUE(empty.value().empty());
}

TEST(CameraConfig, FileLoopDefaultsToTrue) {
  auto r = parse("cameras:\n  - {name: a, source: {type: file, path: /abs/a.avi}}\n");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r.value()[0].source.loop);
  EXPECT_EQ(r.value()[0].source.path, "/abs/a.avi");
}

TEST(CameraConfig, UnknownKeyIsNamed) {
  const auto e = errorOf("cameras:\n  - {name: a, source: {type: pattern}, fsp: 30}\n");
  EXPECT_NE(e.find("cameras[0].fsp"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(CameraConfig, KeyOfAnotherSourceTypeIsUnknown) {
  const auto e = errorOf(
      "cameras:\n  - {name: a, source: {type: v4l2, device: /dev/video0, "
      "path: x.avi}}\n");
  EXPECT_NE(e.find("cameras[0].source.path"), std::string::npos) << e;
}

TEST(CameraConfig, BadTypeIsNamed) {
  const auto e = errorOf(
      "cameras:\n  - {name: a, source: {type: pattern}, width: wide, "
      "height: 10}\n");
  EXPECT_NE(e.find("cameras[0].width"), std::string::npos) << e;
  EXPECT_NE(e.find("expected an integer"), std::string::npos) << e;
  const auto e2 =
      errorOf("cameras:\n  - {name: a, source: {type: file, path: a.avi, loop: sometimes}}\n");
  EXPECT_NE(e2.find("cameras[0].source.loop"), std::string::npos) << e2;
}

TEST(CameraConfig, DuplicateNames) {
  const auto e = errorOf(
      "cameras:\n  - {name: a, source: {type: pattern}}\n  - {name: a, source: {type: "
      "pattern}}\n");
  EXPECT_NE(e.find("cameras[1].name"), std::string::npos) << e;
  EXPECT_NE(e.find("already used by cameras[0]"), std::string::npos) << e;
}

TEST(CameraConfig, AtMostEightCameras) {
  std::string y = "cameras:\n";
  for (int i = 0; i < 9; ++i)
    y += "  - {name: c" + std::to_string(i) + ", source: {type: pattern}}\n";
  const auto e = errorOf(y);
  EXPECT_NE(e.find("cameras: at most 8 cameras (got 9)"), std::string::npos) << e;
  y = "cameras:\n";
  for (int i = 0; i < 8; ++i)
    y += "  - {name: c" + std::to_string(i) + ", source: {type: pattern}}\n";
  EXPECT_TRUE(parse(y).ok());
}

TEST(CameraConfig, BadResizeMode) {
  const auto e =
      errorOf("cameras:\n  - {name: a, source: {type: pattern}, preprocess: {resize: zoom}}\n");
  EXPECT_NE(e.find("cameras[0].preprocess.resize"), std::string::npos) << e;
  EXPECT_NE(e.find("letterbox, crop, stretch"), std::string::npos) << e;
}

TEST(CameraConfig, MissingPath) {
  const auto e = errorOf("cameras:\n  - {name: a, source: {type: file}}\n");
  EXPECT_NE(e.find("cameras[0].source"), std::string::npos) << e;
  EXPECT_NE(e.find("missing required key 'path'"), std::string::npos) << e;
}

TEST(CameraConfig, MissingNameOrSource) {
  EXPECT_NE(errorOf("cameras:\n  - {source: {type: pattern}}\n").find("'name'"), std::string::npos);
  EXPECT_NE(errorOf("cameras:\n  - {name: a}\n").find("'source'"), std::string::npos);
}

TEST(CameraConfig, RangeAndFormatChecks) {
  struct Case {
    const char* yaml;
    const char* key;
  };
  const Case cases[] = {
      {"{name: a, source: {type: pattern}, preprocess: {pad_value: 256}}", "preprocess.pad_value"},
      {"{name: a, source: {type: pattern}, preprocess: {width: 0}}", "preprocess.width"},
      {"{name: a, source: {type: pattern}, preprocess: {mean: [0.5, 0.5]}}", "preprocess.mean"},
      {"{name: a, source: {type: pattern}, preprocess: {std: [1, 0, 1]}}", "preprocess.std"},
      {"{name: a, source: {type: pattern}, max_staleness_s: 0}", "max_staleness_s"},
      {"{name: a, source: {type: pattern}, reopen: {initial_backoff_s: 1, max_backoff_s: 0.5}}",
       "reopen.max_backoff_s"},
      {"{name: a, source: {type: pattern}, width: 640}", "width"},
      {"{name: a, source: {type: pattern}, fps: -1}", "fps"},
      {"{name: a, source: {type: pattern}, pixel_format: MJPG}", "pixel_format"},
      {"{name: a, source: {type: v4l2, device: /dev/video0}, pixel_format: MJPEG}", "pixel_format"},
      {"{name: a, source: {type: gstreamer, pipeline: 'videotestsrc ! autovideosink'}}",
       "source.pipeline"},
      {"{name: a, source: {type: rtsp, url: http://cam/stream}}", "source.url"},
      {"{name: a, source: {type: usb}}", "source.type"},
      {"{name: 'has space', source: {type: pattern}}", "name"},
  };
  for (const auto& c : cases) {
    const auto e = errorOf(std::string("cameras:\n  - ") + c.yaml + "\n");
    EXPECT_NE(e.find(std::string("cameras[0].") + c.key), std::string::npos)
        << c.yaml << "\n -> " << e;
  }
}

TEST(CameraConfig, NotAList) {
  const auto e = errorOf("cameras: {name: a}\n");
  EXPECT_NE(e.find("expected a list"), std::string::npos) << e;
}

TEST(CameraConfig, RtspParsesWithoutAServer) {
  // Parse-only: there is no RTSP server here (docs/cameras.md says how to test one).
  auto r = parse(
      "cameras:\n  - {name: ip, source: {type: rtsp, url: 'rtsps://u:p@cam/live'}, "
      "fps: 15}\n");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.value()[0].source.url, "rtsps://u:p@cam/live");
}

}  // namespace
}  // namespace drift::vision
