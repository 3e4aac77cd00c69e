// Malformed observation-board contents written by another process (through a raw mapping of
// the named segment): every read gives a status, never a crash or an out-of-bounds copy.

#include <gtest/gtest.h>

#include "vision/boards/observation_board.hpp"
#include "tests/support/test_config.hpp"
#include "tests/unit/vision/boards/board_fixture.hpp"

namespace drift::vision {
namespace {

using test::fillPixels;
using test::firstBadPixel;
using test::obsMeta;

class MalformedObservation : public ::testing::Test {
 protected:
  void SetUp() override {
    ObservationBoardSpec s;
    s.cameras = {"front"};
    s.width = 16;
    s.height = 8;
    s.joints = 2;
    auto w = ObservationBoard::create(name_, s);
    ASSERT_TRUE(w.ok()) << w.error();
    writer_.emplace(std::move(w.value()));
    for (uint64_t seq = 1; seq <= 2; ++seq) {
      fillPixels(writer_->beginWrite(0), 0, seq);
      ASSERT_EQ(writer_->commitWrite(0, obsMeta(0, seq, 2)), seq);
    }
    auto r = ObservationBoard::open(name_);
    ASSERT_TRUE(r.ok()) << r.error();
    reader_.emplace(std::move(r.value()));
    raw_ = std::make_unique<test::RawShm>(name_);
    px_.resize(reader_->pixelBytes());
  }
  ObsBufferHeader* latestBuffer() const {
    const auto* h = raw_->at<ObsHeader>(0);
    const auto* ctl = raw_->at<ObsCameraControl>(h->cameras_offset);
    return raw_->at<ObsBufferHeader>(h->cameras_offset + h->buffer_offset +
                                     (ctl->latest.load() & 1U) * h->buffer_stride);
  }
  BoardStatus read() { return reader_->readLatest(0, meta_, px_); }

  std::string name_ = drift::test::uniqueShmName("obsbad");
  std::optional<ObservationBoard> writer_, reader_;
  std::unique_ptr<test::RawShm> raw_;
  ObservationMeta meta_;
  std::vector<uint8_t> px_;
};

TEST_F(MalformedObservation, CountsAndSizes) {
  ASSERT_EQ(read(), BoardStatus::kOk);
  ObsBufferHeader* b = latestBuffer();
  b->joints.store(config::kMaxJoints + 100);
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->joints.store(3);  // more than the board's joints
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->joints.store(2);
  b->width.store(1u << 30);
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->width.store(16);
  b->height.store(0);
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->height.store(8);
  b->channels.store(4);
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->channels.store(3);
  b->frame_seq.store(0);
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
  b->frame_seq.store(2);
  ASSERT_EQ(read(), BoardStatus::kOk);
  EXPECT_EQ(firstBadPixel(px_, 0, 2), -1);
}

TEST_F(MalformedObservation, GeometryChangedAfterOpenIsNotTrusted) {
  // The reader copies with the geometry it validated at open, whatever the header says now.
  auto* h = raw_->at<ObsHeader>(0);
  h->pixel_bytes = 1ULL << 40;
  h->buffer_stride = 1ULL << 40;
  h->width = 4096;
  ASSERT_EQ(read(), BoardStatus::kOk);
  EXPECT_EQ(firstBadPixel(px_, 0, 2), -1);
}

TEST_F(MalformedObservation, GenerationLeftOddByAKilledWriter) {
  // The writer only ever leaves the back buffer odd: readers are not affected.
  const auto* h = raw_->at<ObsHeader>(0);
  auto* ctl = raw_->at<ObsCameraControl>(h->cameras_offset);
  const uint64_t front = ctl->latest.load() & 1U;
  auto* back = raw_->at<ObsBufferHeader>(h->cameras_offset + h->buffer_offset +
                                         (front ^ 1U) * h->buffer_stride);
  back->gen.store(back->gen.load() + 1);
  ASSERT_EQ(read(), BoardStatus::kOk);
  EXPECT_EQ(meta_.frame_seq, 2U);
  // A protocol breach (the front buffer odd) is kBusy after bounded retries.
  ObsBufferHeader* b = latestBuffer();
  b->gen.store(b->gen.load() + 1);
  EXPECT_EQ(read(), BoardStatus::kBusy);
  b->gen.store(b->gen.load() - 1);
  // A new writer continues past the odd generation of the back buffer.
  fillPixels(writer_->beginWrite(0), 0, 3);
  ASSERT_EQ(writer_->commitWrite(0, obsMeta(0, 3, 2)), 3U);
  ASSERT_EQ(read(), BoardStatus::kOk);
  EXPECT_EQ(meta_.frame_seq, 3U);
  EXPECT_EQ(firstBadPixel(px_, 0, 3), -1);
  EXPECT_EQ(latestBuffer()->gen.load() % 2, 0U);
}

TEST_F(MalformedObservation, LatestNamingGarbage) {
  const auto* h = raw_->at<ObsHeader>(0);
  auto* ctl = raw_->at<ObsCameraControl>(h->cameras_offset);
  ctl->latest.store(~0ULL);  // seq far ahead of the buffer's frame_seq
  EXPECT_EQ(read(), BoardStatus::kCorrupt);
}

TEST_F(MalformedObservation, Instruction) {
  ASSERT_EQ(writer_->writeInstruction("open the drawer"), BoardStatus::kOk);
  const auto* h = raw_->at<ObsHeader>(0);
  auto* ib = raw_->at<ObsInstructionBlock>(h->instruction_offset);
  std::string text;
  ib->length.store(100000);
  EXPECT_EQ(reader_->readInstruction(text), BoardStatus::kCorrupt);
  ib->length.store(15);
  ASSERT_EQ(reader_->readInstruction(text), BoardStatus::kOk);
  EXPECT_EQ(text, "open the drawer");
  ib->gen.store(ib->gen.load() + 1);
  EXPECT_EQ(reader_->readInstruction(text), BoardStatus::kBusy);
}

}  // namespace
}  // namespace drift::vision
