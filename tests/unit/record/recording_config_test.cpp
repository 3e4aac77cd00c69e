// The `recording:` section: defaults, paths relative to the file, strict keys and bounds.
#include <gtest/gtest.h>

#include "config/config.hpp"
#include "tests/support/test_config.hpp"

namespace drift::config {
namespace {

Result<Config> withRecording(const std::string& section) {
  return parseConfig(test::smallConfigYaml() + "recording:\n" + section, "/etc/drift/robot.yaml");
}

TEST(RecordingConfig, DefaultsAndRelativeDir) {
  auto off = parseConfig(test::smallConfigYaml(), "/etc/drift/robot.yaml");
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_FALSE(off->recording.enabled);
  auto c = withRecording("  enabled: true\n  dir: rec\n  autostart: true\n  compression: none\n");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_TRUE(c->recording.enabled);
  EXPECT_TRUE(c->recording.autostart);
  EXPECT_EQ(c->recording.dir, "/etc/drift/rec");
  EXPECT_EQ(c->recording.compression, "none");
  EXPECT_EQ(c->recording.max_file_bytes, 256ULL << 20);
  EXPECT_EQ(c->recording.ring_ticks, 1024U);
  EXPECT_TRUE(c->recording.cameras_enabled);
  EXPECT_EQ(c->recording.jpeg_quality, 90);
  EXPECT_EQ(c->recording.cameras_max_fps, 0.0);
  auto cam = withRecording("  cameras: {enabled: false, jpeg_quality: 55, max_fps: 7.5}\n");
  ASSERT_TRUE(cam.ok()) << cam.error();
  EXPECT_FALSE(cam->recording.cameras_enabled);
  EXPECT_EQ(cam->recording.jpeg_quality, 55);
  EXPECT_EQ(cam->recording.cameras_max_fps, 7.5);
}

TEST(RecordingConfig, StrictKeysAndBounds) {
  struct Case {
    const char* yaml;
    const char* want;
  };
  const Case cases[] = {
      {"  enabled: true\n  directory: x\n", "recording.directory"},
      {"  compression: lz4\n", "recording.compression"},
      {"  max_file_bytes: 1000\n", "recording.max_file_bytes: must be >= 1 MiB"},
      {"  max_file_bytes: 2097152\n  max_dir_bytes: 1048576\n", "recording.max_dir_bytes"},
      {"  chunk_bytes: 100\n", "recording.chunk_bytes"},
      {"  ring_ticks: 8\n", "recording.ring_ticks"},
      {"  ring_chunks: 1\n", "recording.ring_chunks"},
      {"  enabled: maybe\n", "recording.enabled"},
      {"  cameras: {jpeg_quality: 0}\n", "recording.cameras.jpeg_quality: must be in [1, 100]"},
      {"  cameras: {jpeg_quality: 101}\n", "recording.cameras.jpeg_quality"},
      {"  cameras: {max_fps: -1}\n", "recording.cameras.max_fps"},
      {"  cameras: {quality: 80}\n", "recording.cameras.quality"},
  };
  for (const Case& c : cases) {
    auto r = withRecording(c.yaml);
    ASSERT_FALSE(r.ok()) << c.yaml;
    EXPECT_NE(r.error().find(c.want), std::string::npos) << r.error();
    EXPECT_NE(r.error().find("robot.yaml:"), std::string::npos) << r.error();  // file:line
  }
}

}  // namespace
}  // namespace drift::config
