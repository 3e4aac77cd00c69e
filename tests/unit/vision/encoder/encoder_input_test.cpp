// Bad input sizes and values give a status, never UB, and leave the outputs untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "encoder_test_util.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {
namespace {

class EncoderInput : public ::testing::Test {
 protected:
  void SetUp() override {
    auto e = VisionEncoder::load(test::goldenDir() + "/small_k2.safetensors", 2);
    ASSERT_TRUE(e.ok()) << e.error();
    enc_ = std::make_unique<VisionEncoder>(std::move(*e));
    const auto& d = enc_->dims();
    frame_.assign(static_cast<std::size_t>(3 * d.image_size * d.image_size), 0.25f);
    reset(2);
  }
  void reset(int cams) {
    const auto S = static_cast<std::size_t>(enc_->outputTokens(cams));
    tokens_.assign(S * static_cast<std::size_t>(enc_->dims().vl_dim), -3.0f);
    is_image_.assign(S, 7);
    valid_.assign(S, 7);
  }
  bool untouched() const {
    for (float v : tokens_)
      if (v != -3.0f) return false;
    for (std::size_t i = 0; i < is_image_.size(); ++i)
      if (is_image_[i] != 7 || valid_[i] != 7) return false;
    return true;
  }
  EncoderStatus run(std::vector<std::span<const float>> imgs, std::vector<std::int32_t> ids) {
    return enc_->encode(imgs, ids, tokens_, is_image_, valid_);
  }

  std::unique_ptr<VisionEncoder> enc_;
  std::vector<float> frame_;
  std::vector<float> tokens_;
  std::vector<std::uint8_t> is_image_, valid_;
};

TEST_F(EncoderInput, Valid) {
  EXPECT_EQ(run({frame_, frame_}, {2, 3}), EncoderStatus::kOk);
  EXPECT_FALSE(untouched());
  // Text rows: 2 valid, then zero padding.
  const auto vl = static_cast<std::size_t>(enc_->dims().vl_dim);
  const std::size_t first_text = 2 * static_cast<std::size_t>(enc_->dims().image_tokens);
  EXPECT_EQ(valid_[first_text + 1], 1);
  EXPECT_EQ(valid_[first_text + 2], 0);
  EXPECT_EQ(is_image_[first_text], 0);
  EXPECT_EQ(is_image_[0], 1);
  EXPECT_EQ(tokens_[(first_text + 2) * vl], 0.0f);
}

TEST_F(EncoderInput, CameraCount) {
  EXPECT_EQ(run({}, {}), EncoderStatus::kBadCameraCount);
  reset(3);
  EXPECT_EQ(run({frame_, frame_, frame_}, {}), EncoderStatus::kBadCameraCount);
  EXPECT_TRUE(untouched());
}

TEST_F(EncoderInput, ImageSize) {
  std::vector<float> small(frame_.size() - 1, 0.0f);
  EXPECT_EQ(run({frame_, small}, {}), EncoderStatus::kBadImageSize);
  EXPECT_EQ(run({frame_, std::span<const float>()}, {}), EncoderStatus::kBadImageSize);
  EXPECT_TRUE(untouched());
}

TEST_F(EncoderInput, NonFiniteImage) {
  auto bad = frame_;
  bad[bad.size() / 2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(run({frame_, bad}, {}), EncoderStatus::kNonFiniteImage);
  bad[bad.size() / 2] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(run({bad, frame_}, {}), EncoderStatus::kNonFiniteImage);
  EXPECT_TRUE(untouched());
}

TEST_F(EncoderInput, TextIds) {
  const int T = enc_->dims().max_text_tokens;
  const int V = static_cast<int>(enc_->dims().vocab.size());
  EXPECT_EQ(run({frame_, frame_}, std::vector<std::int32_t>(static_cast<std::size_t>(T) + 1, 2)),
            EncoderStatus::kTooManyTextTokens);
  EXPECT_EQ(run({frame_, frame_}, {2, 0}), EncoderStatus::kBadTextId);  // <pad> is not a word
  EXPECT_EQ(run({frame_, frame_}, {V}), EncoderStatus::kBadTextId);
  EXPECT_EQ(run({frame_, frame_}, {-1}), EncoderStatus::kBadTextId);
  EXPECT_TRUE(untouched());
}

TEST_F(EncoderInput, OutputShape) {
  std::vector<std::span<const float>> imgs{frame_, frame_};
  std::vector<std::int32_t> ids{2};
  std::span<float> t(tokens_);
  std::span<std::uint8_t> im(is_image_), va(valid_);
  EXPECT_EQ(enc_->encode(imgs, ids, t.first(t.size() - 1), im, va), EncoderStatus::kBadOutputShape);
  EXPECT_EQ(enc_->encode(imgs, ids, t, im.first(im.size() - 1), va),
            EncoderStatus::kBadOutputShape);
  EXPECT_EQ(enc_->encode(imgs, ids, t, im, va.first(1)), EncoderStatus::kBadOutputShape);
  // One camera's worth of outputs for two cameras.
  EXPECT_EQ(enc_->encodeImages(imgs, t.first(t.size() / 2), im.first(2), va.first(2)),
            EncoderStatus::kBadOutputShape);
  EXPECT_EQ(enc_->encodeText(ids, t.first(3), im.first(1), va.first(1)),
            EncoderStatus::kBadOutputShape);
  EXPECT_TRUE(untouched());
}

TEST_F(EncoderInput, Preprocess) {
  const auto& d = enc_->dims();
  ASSERT_EQ(d.image_size, 32);
  constexpr std::size_t n = 32 * 32;
  std::vector<std::uint8_t> rgb(3 * n, 0);
  rgb[0] = 255;  // pixel 0 red
  rgb[4] = 51;   // pixel 1 green
  std::vector<float> chw(3 * n);
  ASSERT_EQ(enc_->preprocessRgb8(rgb, chw), EncoderStatus::kOk);
  EXPECT_FLOAT_EQ(chw[0], (1.0f - d.mean[0]) / d.std[0]);
  EXPECT_FLOAT_EQ(chw[n + 1], (0.2f - d.mean[1]) / d.std[1]);
  EXPECT_FLOAT_EQ(chw[2 * n], -d.mean[2] / d.std[2]);
  EXPECT_EQ(enc_->preprocessRgb8(std::span(rgb).first(3 * n - 1), chw),
            EncoderStatus::kBadImageSize);
  EXPECT_EQ(enc_->preprocessRgb8(rgb, std::span(chw).first(n)), EncoderStatus::kBadImageSize);
}

TEST_F(EncoderInput, StatusMessages) {
  for (int s = 0; s <= static_cast<int>(EncoderStatus::kBadOutputShape); ++s) {
    EXPECT_STRNE(encoderStatusMessage(static_cast<EncoderStatus>(s)), "unknown encoder status");
  }
}

}  // namespace
}  // namespace drift::vision
