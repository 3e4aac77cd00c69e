// Preprocessor (letterbox / crop / stretch, channel order) and normalizeChw, exact values on
// synthetic images; steady-state preprocessing allocates nothing.

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <vector>

#include "tests/support/alloc_guard.hpp"
#include "vision/sensors/preprocess.hpp"

namespace drift::vision {
namespace {

PreprocessConfig cfgOf(int w, int h, ResizeMode m, uint8_t pad = 0, bool rgb = true) {
  PreprocessConfig c;
  c.width = w;
  c.height = h;
  c.resize = m;
  c.pad_value = pad;
  c.rgb = rgb;
  return c;
}

// HWC pixel accessor on the output buffer.
struct View {
  const std::vector<uint8_t>& buf;
  int w;
  const uint8_t* at(int x, int y) const { return &buf[(static_cast<size_t>(y) * w + x) * 3]; }
};

TEST(Preprocess, LetterboxWideSourcePadsTopAndBottom) {
  // 200x100 (2:1) into 100x100: content 100x50 at rows 25..74, pad rows elsewhere.
  Preprocessor p(cfgOf(100, 100, ResizeMode::kLetterbox, 114));
  cv::Mat src(100, 200, CV_8UC3, cv::Scalar(10, 20, 30));  // B, G, R
  std::vector<uint8_t> out(p.rgbBytes(), 0);
  p.toRgb(src, out);
  const auto g = p.geometry(200, 100);
  EXPECT_EQ(g.dst, cv::Rect(0, 25, 100, 50));
  View v{out, 100};
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 100; ++x) {
      const uint8_t* px = v.at(x, y);
      if (y < 25 || y >= 75) {
        ASSERT_EQ(px[0], 114) << x << "," << y;
        ASSERT_EQ(px[1], 114);
        ASSERT_EQ(px[2], 114);
      } else {
        ASSERT_EQ(px[0], 30) << x << "," << y;  // R first
        ASSERT_EQ(px[1], 20);
        ASSERT_EQ(px[2], 10);
      }
    }
  }
}

TEST(Preprocess, LetterboxTallSourcePadsLeftAndRight) {
  // 60x120 (1:2) into 80x80: content 40x80 at columns 20..59.
  Preprocessor p(cfgOf(80, 80, ResizeMode::kLetterbox, 7));
  cv::Mat src(120, 60, CV_8UC3, cv::Scalar(200, 200, 200));
  std::vector<uint8_t> out(p.rgbBytes(), 0);
  p.toRgb(src, out);
  EXPECT_EQ(p.geometry(60, 120).dst, cv::Rect(20, 0, 40, 80));
  View v{out, 80};
  for (int y = 0; y < 80; ++y) {
    for (int x = 0; x < 80; ++x) {
      const uint8_t want = (x < 20 || x >= 60) ? 7 : 200;
      ASSERT_EQ(v.at(x, y)[0], want) << x << "," << y;
      ASSERT_EQ(v.at(x, y)[2], want) << x << "," << y;
    }
  }
}

TEST(Preprocess, LetterboxSameAspectHasNoPadding) {
  Preprocessor p(cfgOf(320, 240, ResizeMode::kLetterbox, 99));
  EXPECT_EQ(p.geometry(640, 480).dst, cv::Rect(0, 0, 320, 240));
  cv::Mat src(480, 640, CV_8UC3, cv::Scalar(1, 2, 3));
  std::vector<uint8_t> out(p.rgbBytes(), 0);
  p.toRgb(src, out);
  for (size_t i = 0; i < out.size(); i += 3) {
    ASSERT_EQ(out[i], 3);
    ASSERT_EQ(out[i + 2], 1);
  }
}

TEST(Preprocess, CenterCropPicksTheMiddle) {
  // 300x100: left third red, middle green, right blue (BGR). A 100x100 crop is all green.
  cv::Mat src(100, 300, CV_8UC3, cv::Scalar(0, 0, 255));
  src.colRange(100, 200).setTo(cv::Scalar(0, 255, 0));
  src.colRange(200, 300).setTo(cv::Scalar(255, 0, 0));
  Preprocessor p(cfgOf(100, 100, ResizeMode::kCrop));
  const auto g = p.geometry(300, 100);
  EXPECT_EQ(g.src, cv::Rect(100, 0, 100, 100));
  EXPECT_EQ(g.dst, cv::Rect(0, 0, 100, 100));
  std::vector<uint8_t> out(p.rgbBytes(), 0);
  p.toRgb(src, out);
  for (size_t i = 0; i < out.size(); i += 3) {
    ASSERT_EQ(out[i], 0) << i;  // R
    ASSERT_EQ(out[i + 1], 255) << i;
    ASSERT_EQ(out[i + 2], 0) << i;
  }
  // Downscaled crop: 600x200 into 50x50 keeps the middle 200x200.
  Preprocessor q(cfgOf(50, 50, ResizeMode::kCrop));
  EXPECT_EQ(q.geometry(600, 200).src, cv::Rect(200, 0, 200, 200));
  // Tall source: the middle rows.
  EXPECT_EQ(q.geometry(100, 300).src, cv::Rect(0, 100, 100, 100));
}

TEST(Preprocess, StretchFillsTheOutput) {
  // 4x2 source, 2 columns red | 2 columns blue, stretched to 8x8: left half red, right blue.
  cv::Mat src(2, 4, CV_8UC3, cv::Scalar(0, 0, 255));
  src.colRange(2, 4).setTo(cv::Scalar(255, 0, 0));
  Preprocessor p(cfgOf(8, 8, ResizeMode::kStretch));
  EXPECT_EQ(p.geometry(4, 2).dst, cv::Rect(0, 0, 8, 8));
  std::vector<uint8_t> out(p.rgbBytes(), 0);
  p.toRgb(src, out);
  View v{out, 8};
  for (int y = 0; y < 8; ++y) {
    // Away from the bilinear seam (columns 3, 4) the colours are exact.
    for (int x : {0, 1, 2}) {
      EXPECT_EQ(v.at(x, y)[0], 255);
      EXPECT_EQ(v.at(x, y)[2], 0);
    }
    for (int x : {5, 6, 7}) {
      EXPECT_EQ(v.at(x, y)[0], 0);
      EXPECT_EQ(v.at(x, y)[2], 255);
    }
  }
  EXPECT_EQ(out.size(), 8U * 8U * 3U);
}

TEST(Preprocess, ChannelOrderRgbAndBgr) {
  cv::Mat src(4, 4, CV_8UC3, cv::Scalar(11, 22, 33));  // B=11 G=22 R=33
  Preprocessor rgb(cfgOf(4, 4, ResizeMode::kStretch, 0, true));
  Preprocessor bgr(cfgOf(4, 4, ResizeMode::kStretch, 0, false));
  std::vector<uint8_t> a(rgb.rgbBytes());
  std::vector<uint8_t> b(bgr.rgbBytes());
  rgb.toRgb(src, a);
  bgr.toRgb(src, b);
  EXPECT_EQ(a[0], 33);
  EXPECT_EQ(a[1], 22);
  EXPECT_EQ(a[2], 11);
  EXPECT_EQ(b[0], 11);
  EXPECT_EQ(b[1], 22);
  EXPECT_EQ(b[2], 33);
}

TEST(Preprocess, GrayAndBgraInputs) {
  Preprocessor p(cfgOf(4, 4, ResizeMode::kStretch));
  std::vector<uint8_t> out(p.rgbBytes());
  p.toRgb(cv::Mat(4, 4, CV_8UC1, cv::Scalar(77)), out);
  EXPECT_EQ(out[0], 77);
  EXPECT_EQ(out[2], 77);
  p.toRgb(cv::Mat(4, 4, CV_8UC4, cv::Scalar(1, 2, 3, 4)), out);
  EXPECT_EQ(out[0], 3);
  EXPECT_EQ(out[2], 1);
}

TEST(Preprocess, RejectsBadInput) {
  Preprocessor p(cfgOf(4, 4, ResizeMode::kStretch));
  std::vector<uint8_t> small(10);
  std::vector<uint8_t> out(p.rgbBytes());
  EXPECT_THROW(p.toRgb(cv::Mat(4, 4, CV_8UC3), small), std::invalid_argument);
  EXPECT_THROW(p.toRgb(cv::Mat(), out), std::invalid_argument);
  EXPECT_THROW(p.toRgb(cv::Mat(4, 4, CV_32FC3), out), std::invalid_argument);
}

// Our resampler (own tables, no per-call allocation) against cv::resize: INTER_AREA when
// shrinking, INTER_LINEAR when enlarging. OpenCV's bilinear is fixed-point, hence +-1..2.
TEST(Preprocess, ResamplerMatchesOpenCv) {
  cv::Mat src(480, 640, CV_8UC3);
  cv::randu(src, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::GaussianBlur(src, src, cv::Size(5, 5), 1.5);  // camera-like, not pure noise
  struct Case {
    cv::Size in;
    cv::Size out;
    int interp;
    double max_diff;
  };
  const Case cases[] = {
      {{640, 480}, {224, 168}, cv::INTER_AREA, 1.0},  // non-integer shrink
      {{640, 480}, {320, 240}, cv::INTER_AREA, 1.0},  // integer shrink
      {{640, 480}, {100, 75}, cv::INTER_AREA, 1.0},
      {{160, 120}, {400, 300}, cv::INTER_LINEAR, 2.0},  // enlarge
  };
  for (const auto& c : cases) {
    cv::Mat in;
    cv::resize(src, in, c.in, 0, 0, cv::INTER_AREA);
    cv::Mat want;
    cv::resize(in, want, c.out, 0, 0, c.interp);
    cv::cvtColor(want, want, cv::COLOR_BGR2RGB);
    Preprocessor p(cfgOf(c.out.width, c.out.height, ResizeMode::kStretch));
    std::vector<uint8_t> got(p.rgbBytes());
    p.toRgb(in, got);
    const cv::Mat got_m(c.out.height, c.out.width, CV_8UC3, got.data());
    cv::Mat diff;
    cv::absdiff(got_m, want, diff);
    double max_diff = 0.0;
    cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
    EXPECT_LE(max_diff, c.max_diff) << c.in << " -> " << c.out;
    EXPECT_LT(cv::norm(got_m, want, cv::NORM_L1) / static_cast<double>(got.size()), 0.5)
        << c.in << " -> " << c.out;
  }
}

TEST(Preprocess, NormalizeChwKnownValues) {
  // 2x1 image: pixel 0 = (255, 0, 51), pixel 1 = (0, 255, 102).
  const std::vector<uint8_t> hwc{255, 0, 51, 0, 255, 102};
  const std::array<float, 3> mean{0.5F, 0.25F, 0.0F};
  const std::array<float, 3> sd{0.5F, 0.25F, 2.0F};
  std::vector<float> chw(6, -99.0F);
  normalizeChw(hwc, 2, 1, mean, sd, chw);
  // Plane R: (1 - 0.5) / 0.5 = 1, (0 - 0.5) / 0.5 = -1.
  EXPECT_NEAR(chw[0], 1.0F, 1e-6F);
  EXPECT_NEAR(chw[1], -1.0F, 1e-6F);
  // Plane G: (0 - 0.25) / 0.25 = -1, (1 - 0.25) / 0.25 = 3.
  EXPECT_NEAR(chw[2], -1.0F, 1e-6F);
  EXPECT_NEAR(chw[3], 3.0F, 1e-6F);
  // Plane B: 0.2 / 2 = 0.1, 0.4 / 2 = 0.2.
  EXPECT_NEAR(chw[4], 0.1F, 1e-6F);
  EXPECT_NEAR(chw[5], 0.2F, 1e-6F);
  std::vector<float> tiny(5);
  EXPECT_THROW(normalizeChw(hwc, 2, 1, mean, sd, tiny), std::invalid_argument);
}

TEST(Preprocess, NormalizeMatchesTheFormulaOnARealImage) {
  cv::Mat src(48, 64, CV_8UC3);
  cv::randu(src, cv::Scalar::all(0), cv::Scalar::all(256));
  PreprocessConfig c = cfgOf(32, 32, ResizeMode::kLetterbox, 0);
  c.mean = {0.485F, 0.456F, 0.406F};
  c.std = {0.229F, 0.224F, 0.225F};
  Preprocessor p(c);
  std::vector<uint8_t> hwc(p.rgbBytes());
  p.toRgb(src, hwc);
  std::vector<float> chw(hwc.size());
  normalizeChw(hwc, 32, 32, c.mean, c.std, chw);
  for (int ch = 0; ch < 3; ++ch) {
    for (int i = 0; i < 32 * 32; ++i) {
      const float want =
          (static_cast<float>(hwc[static_cast<size_t>(i) * 3 + ch]) / 255.0F - c.mean[ch]) /
          c.std[ch];
      ASSERT_NEAR(chw[static_cast<size_t>(ch) * 1024 + i], want, 1e-5F);
    }
  }
}

TEST(Preprocess, SteadyStateDoesNotAllocate) {
  if (!test::allocCountingAvailable())
    GTEST_SKIP() << "allocation counting is off under sanitizers";
  cv::Mat src(480, 640, CV_8UC3);
  cv::randu(src, cv::Scalar::all(0), cv::Scalar::all(256));
  for (const ResizeMode m : {ResizeMode::kLetterbox, ResizeMode::kCrop, ResizeMode::kStretch}) {
    for (const auto& [w, h] : {std::pair{224, 224}, std::pair{640, 480}, std::pair{800, 600}}) {
      Preprocessor p(cfgOf(w, h, m, 3));
      std::vector<uint8_t> out(p.rgbBytes());
      std::vector<float> chw(out.size());
      p.toRgb(src, out);  // first frame: internal buffers are allocated here
      test::AllocGuard g;
      for (int i = 0; i < 20; ++i) {
        p.toRgb(src, out);
        normalizeChw(out, w, h, p.config().mean, p.config().std, chw);
      }
      EXPECT_EQ(g.count(), 0U) << toString(m) << " " << w << "x" << h;
    }
  }
}

}  // namespace
}  // namespace drift::vision
