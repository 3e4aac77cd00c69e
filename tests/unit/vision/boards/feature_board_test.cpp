#include "vision/boards/feature_board.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <limits>

#include "tests/support/alloc_guard.hpp"
#include "tests/support/test_config.hpp"
#include "tests/unit/vision/boards/board_fixture.hpp"

namespace drift::vision {
namespace {

using test::tokenPattern;
using test::tokensMatch;

constexpr uint32_t kS = 6;
constexpr uint32_t kD = 5;

class FeatureBoardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto b = FeatureBoard::createAnonymous({kS, kD});
    ASSERT_TRUE(b.ok()) << b.error();
    board_.emplace(std::move(b.value()));
  }
  FeatureMeta meta(uint32_t s) const {
    FeatureMeta m;
    m.tokens = s;
    m.dim = kD;
    m.n_cameras = 2;
    m.obs_frame_seq[0] = 7;
    m.obs_frame_seq[1] = 9;
    m.obs_capture_ns = 111;
    m.obs_step = 22;
    m.obs_state_ns = 105;
    return m;
  }
  BoardStatus writeSeq(uint64_t seq, uint32_t s = 4) {
    FeatureMeta m = meta(s);
    m.feature_seq = seq;
    tokens_ = tokenPattern(seq == 0 ? board_->latestSeq() + 1 : seq, size_t{s} * kD);
    is_image_.assign(s, 0);
    valid_.assign(s, 1);
    is_image_[0] = 1;
    return board_->write(m, tokens_, is_image_, valid_);
  }
  BoardStatus read(FeatureMeta& m) {
    return board_->read(m, out_tokens_, out_is_image_, out_valid_);
  }
  // The buffer `latest` names, through the raw mapping (as a broken writer process would).
  FeatBufferHeader* latestBuffer() const {
    const auto* h = reinterpret_cast<const FeatHeader*>(board_->rawBase());
    return reinterpret_cast<FeatBufferHeader*>(board_->rawBase() + h->buffers_offset +
                                               (h->latest.load() & 1U) * h->buffer_stride);
  }
  template <typename T>
  T* payload(uint64_t FeatHeader::*field) const {
    const auto* h = reinterpret_cast<const FeatHeader*>(board_->rawBase());
    return reinterpret_cast<T*>(reinterpret_cast<char*>(latestBuffer()) + h->*field);
  }

  std::optional<FeatureBoard> board_;
  std::vector<float> tokens_;
  std::vector<uint8_t> is_image_, valid_;
  std::vector<float> out_tokens_ = std::vector<float>(kS * kD);
  std::vector<uint8_t> out_is_image_ = std::vector<uint8_t>(kS);
  std::vector<uint8_t> out_valid_ = std::vector<uint8_t>(kS);
};

TEST_F(FeatureBoardTest, EmptyBoard) {
  FeatureMeta m;
  EXPECT_EQ(read(m), BoardStatus::kEmpty);
  EXPECT_EQ(board_->latestSeq(), 0U);
  EXPECT_EQ(board_->maxTokens(), kS);
  EXPECT_EQ(board_->dim(), kD);
}

TEST_F(FeatureBoardTest, RoundTripIsBitExact) {
  ASSERT_EQ(writeSeq(0, 5), BoardStatus::kOk);  // 0 = the board assigns latestSeq() + 1
  EXPECT_EQ(board_->latestSeq(), 1U);
  FeatureMeta m;
  ASSERT_EQ(read(m), BoardStatus::kOk);
  EXPECT_EQ(m.feature_seq, 1U);
  EXPECT_EQ(m.tokens, 5U);
  EXPECT_EQ(m.dim, kD);
  EXPECT_EQ(m.n_cameras, 2U);
  EXPECT_EQ(m.obs_frame_seq[0], 7U);
  EXPECT_EQ(m.obs_frame_seq[1], 9U);
  EXPECT_EQ(m.obs_frame_seq[2], 0U);
  EXPECT_EQ(m.obs_capture_ns, 111);
  EXPECT_EQ(m.obs_step, 22);
  EXPECT_EQ(m.obs_state_ns, 105);
  EXPECT_GT(m.written_ns, 0);
  EXPECT_EQ(m.writer_pid, static_cast<uint32_t>(::getpid()));
  EXPECT_TRUE(tokensMatch(out_tokens_.data(), 1, 5 * kD));
  EXPECT_EQ(out_is_image_[0], 1);
  EXPECT_EQ(out_is_image_[1], 0);
  EXPECT_EQ(out_valid_[4], 1);
  // Full S_max, explicit sequence numbers must increase.
  ASSERT_EQ(writeSeq(5, kS), BoardStatus::kOk);
  ASSERT_EQ(read(m), BoardStatus::kOk);
  EXPECT_EQ(m.feature_seq, 5U);
  EXPECT_EQ(m.tokens, kS);
  EXPECT_TRUE(tokensMatch(out_tokens_.data(), 5, kS * kD));
  EXPECT_EQ(writeSeq(5), BoardStatus::kBadArgument);
  EXPECT_EQ(writeSeq(3), BoardStatus::kBadArgument);
  EXPECT_EQ(board_->latestSeq(), 5U);
  ASSERT_EQ(writeSeq(0), BoardStatus::kOk);
  EXPECT_EQ(board_->latestSeq(), 6U);
}

TEST_F(FeatureBoardTest, DoubleBufferAlternates) {
  const auto* h = reinterpret_cast<const FeatHeader*>(board_->rawBase());
  ASSERT_EQ(writeSeq(1), BoardStatus::kOk);
  EXPECT_EQ(h->latest.load(), (1U << 1) | 0U);
  const uint64_t g0 = latestBuffer()->gen.load();
  ASSERT_EQ(writeSeq(2), BoardStatus::kOk);
  EXPECT_EQ(h->latest.load(), (2U << 1) | 1U);
  const auto* b0 = reinterpret_cast<const FeatBufferHeader*>(board_->rawBase() + h->buffers_offset);
  EXPECT_EQ(b0->gen.load(), g0);
  EXPECT_EQ(b0->feature_seq.load(), 1U);
  ASSERT_EQ(writeSeq(3), BoardStatus::kOk);
  EXPECT_EQ(h->latest.load(), (3U << 1) | 0U);
  EXPECT_EQ(b0->gen.load(), g0 + 2);
}

TEST_F(FeatureBoardTest, WriterValidatesItsInput) {
  FeatureMeta m = meta(3);
  std::vector<float> t(3 * kD, 0.5F);
  std::vector<uint8_t> img{1, 0, 0}, val{1, 1, 0};
  EXPECT_EQ(board_->write(m, t, img, val), BoardStatus::kOk);
  auto expect = [&](BoardStatus want, const FeatureMeta& mm, const std::vector<float>& tt,
                    const std::vector<uint8_t>& ii, const std::vector<uint8_t>& vv) {
    const uint64_t before = board_->latestSeq();
    EXPECT_EQ(board_->write(mm, tt, ii, vv), want);
    EXPECT_EQ(board_->latestSeq(), before);  // nothing written
  };
  FeatureMeta bad = m;
  bad.tokens = 0;
  expect(BoardStatus::kBadArgument, bad, {}, {}, {});
  bad = meta(kS + 1);
  expect(BoardStatus::kBadArgument, bad, std::vector<float>((kS + 1) * kD),
         std::vector<uint8_t>(kS + 1), std::vector<uint8_t>(kS + 1, 1));
  bad = m;
  bad.dim = kD + 1;
  expect(BoardStatus::kBadArgument, bad, t, img, val);
  expect(BoardStatus::kBadArgument, m, std::vector<float>(3 * kD - 1), img, val);
  expect(BoardStatus::kBadArgument, m, t, {1, 0}, val);
  expect(BoardStatus::kBadArgument, m, t, img, {1, 7, 0});
  expect(BoardStatus::kBadArgument, m, t, {2, 0, 0}, val);
  expect(BoardStatus::kBadArgument, m, t, img, {0, 0, 0});  // no valid token
  bad = m;
  bad.n_cameras = 9;
  expect(BoardStatus::kBadArgument, bad, t, img, val);
  auto nan = t;
  nan[4] = std::numeric_limits<float>::quiet_NaN();
  expect(BoardStatus::kNonFinite, m, nan, img, val);
  nan[4] = -std::numeric_limits<float>::infinity();
  expect(BoardStatus::kNonFinite, m, nan, img, val);
  // Reader spans too small.
  FeatureMeta out;
  std::vector<float> small(kS * kD - 1);
  EXPECT_EQ(board_->read(out, small, out_is_image_, out_valid_), BoardStatus::kBadArgument);
  EXPECT_EQ(
      board_->read(out, out_tokens_, std::span<uint8_t>(out_is_image_).first(kS - 1), out_valid_),
      BoardStatus::kBadArgument);
}

TEST(FeatureBoard, MetaFromObservationsTakesTheOldestFrame) {
  std::vector<ObservationMeta> frames(3);
  frames[0].frame_seq = 10;
  frames[0].capture_ns = 500;
  frames[0].step = 5;
  frames[0].state_ns = 498;
  frames[1].frame_seq = 4;
  frames[1].capture_ns = 300;
  frames[1].step = 3;
  frames[1].state_ns = 299;
  frames[2].frame_seq = 8;
  frames[2].capture_ns = 400;
  const FeatureMeta m = featureMetaFrom(frames);
  EXPECT_EQ(m.n_cameras, 3U);
  EXPECT_EQ(m.obs_frame_seq[0], 10U);
  EXPECT_EQ(m.obs_frame_seq[1], 4U);
  EXPECT_EQ(m.obs_frame_seq[2], 8U);
  EXPECT_EQ(m.obs_capture_ns, 300);
  EXPECT_EQ(m.obs_step, 3);
  EXPECT_EQ(m.obs_state_ns, 299);
  EXPECT_EQ(m.feature_seq, 0U);
}

// --- malformed contents from another process (through the raw mapping) ---

TEST_F(FeatureBoardTest, MalformedCountsAreCorruptNeverACrash) {
  FeatureMeta m;
  ASSERT_EQ(writeSeq(1), BoardStatus::kOk);
  ASSERT_EQ(writeSeq(2), BoardStatus::kOk);
  FeatBufferHeader* b = latestBuffer();
  b->tokens.store(kS + 1);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->tokens.store(0xFFFFFFFFU);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->tokens.store(0);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->tokens.store(4);
  ASSERT_EQ(read(m), BoardStatus::kOk);
  b->dim.store(kD + 1);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->dim.store(kD);
  b->n_cameras.store(99);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->n_cameras.store(2);
  b->feature_seq.store(0);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->feature_seq.store(1);  // older than what `latest` announces
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  b->feature_seq.store(2);
  ASSERT_EQ(read(m), BoardStatus::kOk);
}

TEST_F(FeatureBoardTest, MalformedMasksAndTokens) {
  FeatureMeta m;
  ASSERT_EQ(writeSeq(1), BoardStatus::kOk);
  auto* valid = payload<uint8_t>(&FeatHeader::valid_offset);
  auto* img = payload<uint8_t>(&FeatHeader::is_image_offset);
  auto* tok = payload<float>(&FeatHeader::tokens_offset);
  valid[2] = 7;
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  valid[2] = 1;
  img[3] = 255;
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);
  img[3] = 0;
  std::fill(valid, valid + 4, 0);
  EXPECT_EQ(read(m), BoardStatus::kCorrupt);  // no valid token
  std::fill(valid, valid + 4, 1);
  valid[5] = 9;  // beyond `tokens`: not looked at
  ASSERT_EQ(read(m), BoardStatus::kOk);
  tok[3 * kD + 2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(read(m), BoardStatus::kNonFinite);
  tok[3 * kD + 2] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(read(m), BoardStatus::kNonFinite);
  tok[3 * kD + 2] = 1.0F;
  ASSERT_EQ(read(m), BoardStatus::kOk);
}

TEST_F(FeatureBoardTest, GenerationLeftOddIsBusyAndTheNextWriterRecovers) {
  FeatureMeta m;
  ASSERT_EQ(writeSeq(1), BoardStatus::kOk);
  FeatBufferHeader* b = latestBuffer();
  const uint64_t g = b->gen.load();
  b->gen.store(g + 1);  // a writer killed inside the buffer `latest` names (protocol breach)
  EXPECT_EQ(read(m), BoardStatus::kBusy);
  ASSERT_EQ(writeSeq(2), BoardStatus::kOk);  // goes to the other buffer
  ASSERT_EQ(read(m), BoardStatus::kOk);
  EXPECT_EQ(m.feature_seq, 2U);
  // Writing the odd buffer again skips past the odd value.
  ASSERT_EQ(writeSeq(3), BoardStatus::kOk);
  ASSERT_EQ(read(m), BoardStatus::kOk);
  EXPECT_EQ(m.feature_seq, 3U);
  EXPECT_EQ(latestBuffer()->gen.load(), g + 4);  // odd g+1 skipped: g+3 while written
  EXPECT_TRUE(tokensMatch(out_tokens_.data(), 3, 4 * kD));
}

TEST(FeatureBoard, NamedOpenValidatesTheHeader) {
  const std::string name = drift::test::uniqueShmName("feat");
  auto w = FeatureBoard::create(name, {16, 8});
  ASSERT_TRUE(w.ok()) << w.error();
  const FeatureBoardSpec want{16, 8};
  auto r = FeatureBoard::open(name, BoardAccess::kWrite, &want);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r->writable());
  const FeatureBoardSpec other{16, 9};
  auto e = FeatureBoard::open(name, BoardAccess::kRead, &other);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("has max_tokens=16 dim=8, expected max_tokens=16 dim=9"),
            std::string::npos)
      << e.error();
  auto obs = ObservationBoard::open(name);
  ASSERT_FALSE(obs.ok());
  EXPECT_NE(obs.error().find("is a feature board"), std::string::npos) << obs.error();
  auto ro = FeatureBoard::open(name);
  ASSERT_TRUE(ro.ok()) << ro.error();
  FeatureMeta m;
  m.tokens = 1;
  m.dim = 8;
  const std::vector<float> t(8, 1.0F);
  const std::vector<uint8_t> one{1};
  EXPECT_EQ(ro->write(m, t, one, one), BoardStatus::kBadArgument);  // read-only mapping
  {
    test::RawShm raw(name);
    auto* h = raw.at<FeatHeader>(0);
    h->prefix.version = 7;
    e = FeatureBoard::open(name);
    ASSERT_FALSE(e.ok());
    EXPECT_NE(e.error().find("layout version 7"), std::string::npos) << e.error();
    h->prefix.version = kBoardLayoutVersion;
    h->dim = 9;
    e = FeatureBoard::open(name);
    ASSERT_FALSE(e.ok());
    EXPECT_NE(e.error().find("layout hash/sizes/offsets differ"), std::string::npos) << e.error();
    h->dim = 0;
    e = FeatureBoard::open(name);
    ASSERT_FALSE(e.ok());
    EXPECT_NE(e.error().find("dim 0 out of range"), std::string::npos) << e.error();
    h->dim = 8;
    h->prefix.total_bytes += 4096;
    e = FeatureBoard::open(name);
    ASSERT_FALSE(e.ok());
    EXPECT_NE(e.error().find("truncated"), std::string::npos) << e.error();
    h->prefix.total_bytes -= 4096;
  }
  EXPECT_TRUE(FeatureBoard::open(name).ok());
  test::truncateShm(name, w->bytes() - 8);
  e = FeatureBoard::open(name);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("truncated"), std::string::npos) << e.error();
  EXPECT_FALSE(FeatureBoard::createAnonymous({0, 8}).ok());
  EXPECT_FALSE(FeatureBoard::createAnonymous({8, kMaxFeatureDim + 1}).ok());
}

TEST(FeatureBoard, ChunkQueueSegmentIsNeverReplaced) {
  const std::string name = drift::test::uniqueShmName("featq");
  {
    auto w = FeatureBoard::create(name, {4, 4});
    ASSERT_TRUE(w.ok()) << w.error();
    test::RawShm raw(name);
    raw.at<BoardPrefix>(0)->magic = kQueueSegmentMagic;
    auto again = FeatureBoard::create(name, {4, 4});
    ASSERT_FALSE(again.ok());
    EXPECT_NE(again.error().find("chunk-queue"), std::string::npos) << again.error();
  }
}

// Both boards' writers and readers allocate nothing after setup (the inference worker and the
// capture threads call them in their loops).
TEST(Boards, WritersAndReadersAllocateNothingAfterSetup) {
  if (!drift::test::allocCountingAvailable()) GTEST_SKIP() << "no allocation counting here";
  ObservationBoardSpec os;
  os.cameras = {"front"};
  os.width = 8;
  os.height = 4;
  os.joints = 2;
  auto obs = ObservationBoard::createAnonymous(os);
  ASSERT_TRUE(obs.ok()) << obs.error();
  auto feat = FeatureBoard::createAnonymous({kS, kD});
  ASSERT_TRUE(feat.ok()) << feat.error();
  std::vector<uint8_t> px(obs->pixelBytes());
  const std::vector<float> tok = tokenPattern(1, kS * kD);
  const std::vector<uint8_t> ones(kS, 1);
  std::vector<float> out(kS * kD);
  std::vector<uint8_t> img(kS), val(kS);
  std::string text;
  text.reserve(kInstructionCapacity);
  ObservationMeta om = test::obsMeta(0, 1, 2);
  FeatureMeta fm;
  fm.tokens = kS;
  fm.dim = kD;
  drift::test::AllocGuard guard;
  for (int i = 0; i < 3; ++i) {
    auto back = obs->beginWrite(0);
    back[0] = static_cast<uint8_t>(i);
    EXPECT_GT(obs->commitWrite(0, om), 0U);
    EXPECT_EQ(obs->readLatest(0, om, px), BoardStatus::kOk);
    EXPECT_EQ(obs->writeInstruction("pick"), BoardStatus::kOk);
    EXPECT_EQ(obs->readInstruction(text), BoardStatus::kOk);
    obs->beat(i);
    fm.feature_seq = 0;
    EXPECT_EQ(feat->write(fm, tok, ones, ones), BoardStatus::kOk);
    EXPECT_EQ(feat->read(fm, out, img, val), BoardStatus::kOk);
    EXPECT_GT(feat->latestSeq(), 0U);
  }
  EXPECT_EQ(guard.count(), 0U);
}

}  // namespace
}  // namespace drift::vision
