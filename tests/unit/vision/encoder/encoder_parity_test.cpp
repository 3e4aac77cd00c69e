// The C++ encoder against the PyTorch reference's goldens (tools/reference/make_demo_encoder.py):
// tiny models with random LayerNorm affine parameters (k = 2 and k = 3 pooling, all patches
// kept, a BF16 export) and the shipped 224x224 demo encoder with 1 and 2 cameras.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "encoder_test_util.hpp"
#include "tests/support/float_compare.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {
namespace {

// The committed goldens were written by PyTorch on another machine; this runs on any CPU and
// kernel path. Longest dot product: the demo encoder's patch embedding, 3 * 16 * 16 = 768;
// 2e-5 of the token scale (~170 eps) is well above the float32 rounding seen on every path
// and far below a wrong patch, position or LayerNorm parameter (>1e-2 of the scale).
constexpr drift::test::ScaledTolerance kTolerance{2e-5f, 768};

struct Inputs {
  std::vector<std::vector<float>> frames;
  std::vector<std::span<const float>> views;
};

Inputs goldenInputs(const VisionEncoder& enc, const test::EncoderCase& c) {
  Inputs in;
  const int s = enc.dims().image_size;
  for (int cam = 0; cam < c.cameras; ++cam) {
    const auto rgb = test::hashImage(cam, s, c.seed);
    std::vector<float> chw(rgb.size());
    EXPECT_EQ(enc.preprocessRgb8(rgb, chw), EncoderStatus::kOk);
    in.frames.push_back(std::move(chw));
  }
  for (const auto& f : in.frames)
    in.views.emplace_back(f);
  return in;
}

class EncoderParity : public ::testing::TestWithParam<std::string> {};

TEST_P(EncoderParity, MatchesReference) {
  auto c = test::loadEncoderCase(GetParam());
  ASSERT_TRUE(c.ok()) << c.error();
  auto enc = VisionEncoder::load(c->model_path, c->cameras, 1);
  ASSERT_TRUE(enc.ok()) << enc.error();

  EXPECT_EQ(enc->tokenize(c->instruction), c->text_ids) << "instruction: " << c->instruction;
  const int S = enc->outputTokens(c->cameras);
  const auto vl = static_cast<std::size_t>(enc->dims().vl_dim);
  ASSERT_EQ(c->tokens.size(), static_cast<std::size_t>(S) * vl);

  Inputs in = goldenInputs(*enc, *c);
  std::vector<float> tokens(c->tokens.size(), -7.0f);
  std::vector<std::uint8_t> is_image(static_cast<std::size_t>(S), 9), valid(is_image);
  ASSERT_EQ(enc->encode(in.views, c->text_ids, tokens, is_image, valid), EncoderStatus::kOk);
  const drift::test::Closeness cl = drift::test::closeness(tokens, c->tokens, kTolerance);
  std::printf(
      "[ parity   ] %-22s max |C++ - PyTorch| = %.3g over %zu values, max|ref| %.3g, "
      "bound %.3g\n",
      GetParam().c_str(), static_cast<double>(cl.max_err), tokens.size(),
      static_cast<double>(cl.scale), static_cast<double>(cl.bound));
  EXPECT_TRUE(drift::test::allCloseScaled(tokens, c->tokens, kTolerance));
  EXPECT_EQ(is_image, c->is_image);
  EXPECT_EQ(valid, c->valid);

  // Two workers split rows and heads statically: bit-identical to one.
  auto enc2 = VisionEncoder::load(c->model_path, c->cameras, 2);
  ASSERT_TRUE(enc2.ok()) << enc2.error();
  std::vector<float> tokens2(tokens.size());
  ASSERT_EQ(enc2->encode(in.views, c->text_ids, tokens2, is_image, valid), EncoderStatus::kOk);
  EXPECT_EQ(tokens2, tokens);

  // encodeImages + encodeText on the two halves == encode.
  const std::size_t rows_img = static_cast<std::size_t>(c->cameras * enc->dims().image_tokens);
  std::vector<float> split(tokens.size(), 5.0f);
  std::vector<std::uint8_t> si(is_image.size(), 7), sv(is_image.size(), 7);
  std::span<float> st(split);
  std::span<std::uint8_t> sis(si), svs(sv);
  ASSERT_EQ(enc->encodeImages(in.views, st.first(rows_img * vl), sis.first(rows_img),
                              svs.first(rows_img)),
            EncoderStatus::kOk);
  ASSERT_EQ(enc->encodeText(c->text_ids, st.subspan(rows_img * vl), sis.subspan(rows_img),
                            svs.subspan(rows_img)),
            EncoderStatus::kOk);
  EXPECT_EQ(split, tokens);
  EXPECT_EQ(si, c->is_image);
  EXPECT_EQ(sv, c->valid);
}

INSTANTIATE_TEST_SUITE_P(Goldens, EncoderParity, ::testing::ValuesIn(test::encoderCaseNames()),
                         [](const auto& p) { return p.param; });

TEST(EncoderParity, GoldensArePresent) {
  EXPECT_GE(test::encoderCaseNames().size(), 7u);
}

TEST(EncoderParity, DemoDims) {
  auto enc = VisionEncoder::load(test::demoModel(), 2);
  ASSERT_TRUE(enc.ok()) << enc.error();
  const EncoderDims& d = enc->dims();
  EXPECT_EQ(d.image_size, 224);
  EXPECT_EQ(d.patch, 16);
  EXPECT_EQ(d.vl_dim, 64);  // the shipped head's (models/sim-demo)
  EXPECT_EQ(enc->outputTokens(2), 2 * d.image_tokens + d.max_text_tokens);
  EXPECT_FLOAT_EQ(d.mean[0], 0.485f);
  EXPECT_FLOAT_EQ(d.std[2], 0.225f);
  EXPECT_EQ(d.vocab[0], "<pad>");
  EXPECT_EQ(d.vocab[1], "<unk>");
}

}  // namespace
}  // namespace drift::vision
