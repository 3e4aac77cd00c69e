// The encoder's output layout is the head's input layout: the demo encoder's tokens drive the
// shipped DrifOv head (models/sim-demo, vl_dim 64), and the chunk depends on the frames.
#include <gtest/gtest.h>

#include <cmath>

#include "encoder_test_util.hpp"
#include "vision/encoder/vision_encoder.hpp"
#include "policy/head/drifov_head.hpp"
#include "tests/support/test_config.hpp"

namespace drift::vision {
namespace {

// The trained head (policy/head/) that consumes the encoder's tokens.
using policy::DrifOvHead;
using policy::HeadLoadOptions;
using policy::HeadRequest;
using policy::HeadStatus;

TEST(EncoderFeedsHead, ShippedHeadRunsOnEncoderTokens) {
  auto enc = VisionEncoder::load(test::demoModel(), 2);
  ASSERT_TRUE(enc.ok()) << enc.error();
  HeadLoadOptions o;
  o.weights_path = drift::test::sourceDir() + "/models/sim-demo/head.safetensors";
  o.stats_path = drift::test::sourceDir() + "/models/sim-demo/stats.json";
  o.max_vl_tokens = enc->outputTokens(2);
  auto head = DrifOvHead::load(o);
  ASSERT_TRUE(head.ok()) << head.error();
  ASSERT_EQ(head->dims().vl_dim, enc->dims().vl_dim);

  const int s = enc->dims().image_size;
  const auto S = static_cast<std::size_t>(enc->outputTokens(2));
  const auto ids = enc->tokenize("pick up the red cube");
  std::vector<float> state(static_cast<std::size_t>(head->dims().state_dim), 0.1f);
  std::vector<std::vector<float>> chunks;
  for (int seed = 0; seed < 2; ++seed) {
    std::vector<std::vector<float>> frames;
    for (int c = 0; c < 2; ++c) {
      frames.emplace_back(static_cast<std::size_t>(3 * s * s));
      ASSERT_EQ(enc->preprocessRgb8(test::hashImage(c, s, 100 + seed), frames.back()),
                EncoderStatus::kOk);
    }
    std::vector<std::span<const float>> views{frames[0], frames[1]};
    std::vector<float> tokens(S * static_cast<std::size_t>(enc->dims().vl_dim));
    std::vector<std::uint8_t> is_image(S), valid(S);
    ASSERT_EQ(enc->encode(views, ids, tokens, is_image, valid), EncoderStatus::kOk);

    HeadRequest r;
    r.vl_tokens = tokens;
    r.is_image = is_image;
    r.token_valid = valid;
    r.feature_seq = static_cast<std::uint64_t>(seed + 1);
    r.state = state;
    std::vector<float> out(
        static_cast<std::size_t>(head->dims().horizon * head->dims().action_dim));
    ASSERT_EQ(head->predict(r, out), HeadStatus::kOk);
    for (float v : out)
      ASSERT_TRUE(std::isfinite(v));
    chunks.push_back(out);
  }
  EXPECT_NE(chunks[0], chunks[1]) << "the chunk does not depend on the camera frames";
}

}  // namespace
}  // namespace drift::vision
