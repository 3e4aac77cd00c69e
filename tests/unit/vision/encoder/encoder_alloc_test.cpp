// encode() after warm-up allocates nothing, on the calling thread or the encoder's workers
// (tests/support/alloc_guard.hpp in its any-thread scope counts new/delete and the malloc
// family on every thread).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "tests/support/alloc_guard.hpp"

#include "encoder_test_util.hpp"
#include "vision/encoder/vision_encoder.hpp"

struct AllocationCounter : drift::test::AllocGuard {
  AllocationCounter() : AllocGuard(drift::test::AllocScope::kAnyThread) {}
};

namespace drift::vision {
namespace {

TEST(EncoderAllocations, CounterSeesNewAndMalloc) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  EXPECT_GE(drift::test::countedSelfTestAllocations(drift::test::AllocScope::kAnyThread),
            3U);  // the counter catches new and malloc
}

class EncoderAllocationsThreads : public ::testing::TestWithParam<int> {};

TEST_P(EncoderAllocationsThreads, EncodeAfterWarmupAllocatesNothing) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  auto enc = VisionEncoder::load(test::demoModel(), 2, GetParam());
  ASSERT_TRUE(enc.ok()) << enc.error();
  const int s = enc->dims().image_size;
  std::vector<std::vector<float>> frames(2,
                                         std::vector<float>(static_cast<std::size_t>(3 * s * s)));
  for (int c = 0; c < 2; ++c) {
    const auto rgb = test::hashImage(c, s, 1);
    ASSERT_EQ(enc->preprocessRgb8(rgb, frames[static_cast<std::size_t>(c)]), EncoderStatus::kOk);
  }
  std::vector<std::span<const float>> two{frames[0], frames[1]}, one{frames[0]};
  const auto ids = enc->tokenize("pick up the red cube");
  const auto S = static_cast<std::size_t>(enc->outputTokens(2));
  std::vector<float> tokens(S * static_cast<std::size_t>(enc->dims().vl_dim));
  std::vector<std::uint8_t> is_image(S), valid(S);
  ASSERT_EQ(enc->encode(two, ids, tokens, is_image, valid), EncoderStatus::kOk);  // warm-up

  const auto S1 = static_cast<std::size_t>(enc->outputTokens(1));
  const auto vl = static_cast<std::size_t>(enc->dims().vl_dim);
  std::int32_t id_buf[16];
  long n_two = 0, n_one = 0, n_text = 0, n_rejected = 0;
  {
    AllocationCounter c;
    for (int i = 0; i < 2; ++i)
      (void)enc->encode(two, ids, tokens, is_image, valid);
    n_two = c.count();
  }
  {
    AllocationCounter c;
    (void)enc->encode(one, ids, std::span(tokens).first(S1 * vl), std::span(is_image).first(S1),
                      std::span(valid).first(S1));
    n_one = c.count();
  }
  {
    AllocationCounter c;
    const int n = enc->tokenize("Place the blue ball in the bowl, then go home!", id_buf);
    (void)enc->encodeText(
        std::span<const std::int32_t>(id_buf, static_cast<std::size_t>(n)),
        std::span(tokens).last(static_cast<std::size_t>(enc->dims().max_text_tokens) * vl),
        std::span(is_image).last(static_cast<std::size_t>(enc->dims().max_text_tokens)),
        std::span(valid).last(static_cast<std::size_t>(enc->dims().max_text_tokens)));
    n_text = c.count();
  }
  {
    AllocationCounter c;
    (void)enc->encode(two, ids, std::span(tokens).first(3), is_image, valid);
    n_rejected = c.count();
  }
  EXPECT_EQ(n_two, 0);
  EXPECT_EQ(n_one, 0);
  EXPECT_EQ(n_text, 0);
  EXPECT_EQ(n_rejected, 0);
}

INSTANTIATE_TEST_SUITE_P(Threads, EncoderAllocationsThreads, ::testing::Values(1, 2));

}  // namespace
}  // namespace drift::vision
