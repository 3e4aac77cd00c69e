// The synthetic pattern: its frame index survives JPEG compression and resizing.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vision/sensors/pattern_source.hpp"

namespace drift::vision {
namespace {

TEST(Pattern, IndexRoundTripsRawJpegAndResized) {
  for (const uint64_t idx : {0ULL, 1ULL, 2ULL, 255ULL, 12345ULL, 65535ULL}) {
    cv::Mat img;
    drawTestPattern(img, 640, 480, idx);
    ASSERT_EQ(img.type(), CV_8UC3);
    ASSERT_EQ(img.cols, 640);
    EXPECT_EQ(decodeFrameIndex(img), static_cast<int64_t>(idx));
    std::vector<uint8_t> jpg;
    ASSERT_TRUE(cv::imencode(".jpg", img, jpg, {cv::IMWRITE_JPEG_QUALITY, 30}));
    const cv::Mat back = cv::imdecode(jpg, cv::IMREAD_COLOR);
    EXPECT_EQ(decodeFrameIndex(back), static_cast<int64_t>(idx)) << "after JPEG q30";
    cv::Mat small;
    cv::resize(back, small, cv::Size(160, 120), 0, 0, cv::INTER_AREA);
    EXPECT_EQ(decodeFrameIndex(small), static_cast<int64_t>(idx)) << "after resize";
    cv::Mat rgb;
    cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
    EXPECT_EQ(decodeFrameIndex(rgb), static_cast<int64_t>(idx)) << "channel order";
  }
  cv::Mat img;
  drawTestPattern(img, 64, 48, 70000);
  EXPECT_EQ(decodeFrameIndex(img), 70000 % 65536);  // modulo 2^16
}

TEST(Pattern, GradientMovesWithTheIndex) {
  cv::Mat a;
  cv::Mat b;
  drawTestPattern(a, 64, 48, 4);
  drawTestPattern(b, 64, 48, 5);
  EXPECT_GT(cv::norm(a.rowRange(24, 48), b.rowRange(24, 48), cv::NORM_L1), 0.0);
}

TEST(Pattern, NonPatternImagesDoNotDecode) {
  EXPECT_EQ(decodeFrameIndex(cv::Mat()), -1);
  EXPECT_EQ(decodeFrameIndex(cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(128))), -1);
  EXPECT_EQ(decodeFrameIndex(cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(0))), -1);  // too small
}

TEST(Pattern, SourceCountsFramesAcrossReopens) {
  CameraConfig cfg;
  cfg.source.type = SourceType::kPattern;
  cfg.width = 128;
  cfg.height = 96;
  cfg.fps = 15;
  PatternSource s(cfg);
  cv::Mat img;
  EXPECT_EQ(s.grab(img), GrabStatus::kError);  // not open
  ASSERT_TRUE(s.open().ok());
  EXPECT_DOUBLE_EQ(s.paceFps(), 15.0);
  ASSERT_EQ(s.grab(img), GrabStatus::kOk);
  EXPECT_EQ(img.cols, 128);
  EXPECT_EQ(img.rows, 96);
  EXPECT_EQ(decodeFrameIndex(img), 0);
  s.close();
  ASSERT_TRUE(s.open().ok());
  ASSERT_EQ(s.grab(img), GrabStatus::kOk);
  EXPECT_EQ(decodeFrameIndex(img), 1);
  EXPECT_EQ(s.describe(), "pattern 128x96@15");
}

}  // namespace
}  // namespace drift::vision
