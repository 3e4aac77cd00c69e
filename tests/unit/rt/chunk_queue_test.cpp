#include "rt/chunk_queue.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>

#include "tests/support/test_config.hpp"
#include "tests/unit/rt/queue_fixture.hpp"

namespace drift::rt {
namespace {

using test::meta;
using test::pattern;
using test::patternRows;
using test::smallSpec;
using Event = PollResult::Event;

class ChunkQueue : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = ShmSegment::createAnonymous(smallSpec());
    ASSERT_TRUE(s.ok()) << s.error();
    seg_.emplace(std::move(s.value()));
    auto w = ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok()) << w.error();
    writer_.emplace(std::move(w.value()));
  }
  void setStep(int64_t k) { seg_->telemetry()->current_step.store(k); }
  PublishResult pub(uint64_t tag, const ChunkMeta& m, uint32_t rows = 8) {
    const auto v = patternRows(tag, rows, 3);
    return writer_->publish(m, v, rows, {});
  }
  uint64_t epoch() const { return seg_->header()->epoch.load(); }
  std::optional<ShmSegment> seg_;
  std::optional<ChunkWriter> writer_;
};

TEST_F(ChunkQueue, NothingPublishedMeansNoChunk) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  EXPECT_EQ(r.pollFromRT(0, epoch()).event, Event::kNone);
  EXPECT_FALSE(r.current().valid());
  float row[3];
  EXPECT_EQ(r.readRowFromRT(0, row), RowStatus::kOutOfRange);
}

TEST_F(ChunkQueue, AdoptsChunkCoveringStepAndReadsExactRows) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(7, meta(10, 8)).ok());
  const PollResult p = r.pollFromRT(12, epoch());
  ASSERT_EQ(p.event, Event::kAdopted);
  EXPECT_EQ(p.delay, 4);  // k_adopt - obs_step
  EXPECT_EQ(p.seq, 1U);
  EXPECT_FALSE(p.late);
  float row[3];
  ASSERT_EQ(r.readRowFromRT(12, row), RowStatus::kOk);
  for (uint32_t j = 0; j < 3; ++j)
    EXPECT_EQ(row[j], pattern(7, 2, j));
  EXPECT_EQ(r.readRowFromRT(9, row), RowStatus::kOutOfRange);
  EXPECT_EQ(r.readRowFromRT(18, row), RowStatus::kOutOfRange);
  ASSERT_EQ(r.readRowFromRT(17, row), RowStatus::kOk);
  EXPECT_EQ(row[0], pattern(7, 7, 0));
  // Polling again without a new publication changes nothing.
  EXPECT_EQ(r.pollFromRT(13, epoch()).event, Event::kNone);
  EXPECT_EQ(r.current().seq, 1U);
}

TEST_F(ChunkQueue, FutureChunkWaitsForItsStartStep) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(2, meta(5)).ok());
  EXPECT_EQ(r.pollFromRT(3, epoch()).event, Event::kPending);
  EXPECT_EQ(r.current().seq, 1U);  // keeps executing the old one
  EXPECT_EQ(r.pollFromRT(4, epoch()).event, Event::kPending);
  const PollResult p = r.pollFromRT(5, epoch());
  EXPECT_EQ(p.event, Event::kAdopted);
  EXPECT_EQ(r.current().seq, 2U);
  float row[3];
  ASSERT_EQ(r.readRowFromRT(5, row), RowStatus::kOk);
  EXPECT_EQ(row[1], pattern(2, 0, 1));
}

TEST_F(ChunkQueue, NewestChunkWinsAndSupersededCandidateIsReported) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(2, meta(6)).ok());
  EXPECT_EQ(r.pollFromRT(1, epoch()).event, Event::kPending);
  ASSERT_TRUE(pub(3, meta(2)).ok());
  const PollResult p = r.pollFromRT(2, epoch());
  EXPECT_EQ(p.event, Event::kAdopted);
  EXPECT_EQ(p.superseded_seq, 2U);
  EXPECT_EQ(r.current().seq, 3U);
}

TEST_F(ChunkQueue, ExpiredChunkIsRejectedAtAdoption) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  const PollResult p = r.pollFromRT(8, epoch());  // rows cover 0..7
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kInPast);
  EXPECT_FALSE(r.current().valid());
}

TEST_F(ChunkQueue, PublishRejectionReasonsAreCounted) {
  auto* t = seg_->telemetry();
  const auto count = [&](RejectReason r) {
    return t->publish_rejected[static_cast<uint32_t>(r)].load();
  };
  std::vector<float> rows = patternRows(1, 8, 3);
  EXPECT_EQ(writer_->publish(meta(0), rows, 0, {}).reason, RejectReason::kEmpty);
  std::vector<float> big = patternRows(1, 9, 3);
  EXPECT_EQ(writer_->publish(meta(0), big, 9, {}).reason, RejectReason::kTooManyRows);
  EXPECT_EQ(writer_->publish(meta(0), rows, 7, {}).reason, RejectReason::kBadDims);
  const uint8_t short_mask[2] = {1, 1};
  EXPECT_EQ(writer_->publish(meta(0), rows, 8, short_mask).reason, RejectReason::kBadDims);
  const uint8_t bad_mask[3] = {1, 2, 1};
  EXPECT_EQ(writer_->publish(meta(0), rows, 8, bad_mask).reason, RejectReason::kBadMask);
  EXPECT_EQ(writer_->publish(meta(0, 0, 9), rows, 8, {}).reason, RejectReason::kBadPrefix);
  EXPECT_EQ(writer_->publish(meta(0, 0, 2, 3), rows, 8, {}).reason, RejectReason::kBadPrefix);
  rows[5] = std::nanf("");
  EXPECT_EQ(writer_->publish(meta(0), rows, 8, {}).reason, RejectReason::kNonFinite);
  rows[5] = INFINITY;
  EXPECT_EQ(writer_->publish(meta(0), rows, 8, {}).reason, RejectReason::kNonFinite);
  rows = patternRows(1, 8, 3);
  ChunkMeta stale = meta(0);
  stale.epoch = epoch() + 5;
  EXPECT_EQ(writer_->publish(stale, rows, 8, {}).reason, RejectReason::kStaleEpoch);
  setStep(100);
  EXPECT_EQ(writer_->publish(meta(92), rows, 8, {}).reason, RejectReason::kInPast);
  EXPECT_TRUE(writer_->publish(meta(93), rows, 8, {}).ok());  // last row is step 100
  EXPECT_EQ(count(RejectReason::kEmpty), 1U);
  EXPECT_EQ(count(RejectReason::kTooManyRows), 1U);
  EXPECT_EQ(count(RejectReason::kBadDims), 2U);
  EXPECT_EQ(count(RejectReason::kBadMask), 1U);
  EXPECT_EQ(count(RejectReason::kBadPrefix), 2U);
  EXPECT_EQ(count(RejectReason::kNonFinite), 2U);
  EXPECT_EQ(count(RejectReason::kStaleEpoch), 1U);
  EXPECT_EQ(count(RejectReason::kInPast), 1U);
  EXPECT_EQ(t->published.load(), 1U);
  EXPECT_EQ(seg_->header()->latest.load() >> 8, 1U);  // rejected chunks consumed no seq
}

TEST_F(ChunkQueue, EpochBumpDropsHeldChunkAndRejectsOldOnes) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const uint64_t old_epoch = epoch();
  seg_->header()->epoch.fetch_add(1);
  EXPECT_EQ(r.pollFromRT(1, epoch()).event, Event::kNone);
  EXPECT_FALSE(r.current().valid());
  ChunkMeta m = meta(2);
  m.epoch = old_epoch;  // planned before the reset: the writer refuses it
  EXPECT_EQ(writer_->publish(m, patternRows(2, 8, 3), 8, {}).reason, RejectReason::kStaleEpoch);
  // A chunk that passed publish just before the bump is refused by the reader.
  ASSERT_TRUE(pub(3, meta(2)).ok());
  seg_->header()->epoch.fetch_add(1);
  const PollResult p = r.pollFromRT(2, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kStaleEpoch);
}

TEST_F(ChunkQueue, LateChunkAcceptSwitchesAtCurrentRow) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(2, meta(2, 2, 3)).ok());  // committed prefix covers steps 2..4
  const PollResult p = r.pollFromRT(5, epoch());
  EXPECT_EQ(p.event, Event::kAdopted);
  EXPECT_TRUE(p.late);
  EXPECT_EQ(p.delay, 3);
  float row[3];
  ASSERT_EQ(r.readRowFromRT(5, row), RowStatus::kOk);
  EXPECT_EQ(row[0], pattern(2, 3, 0));
}

TEST_F(ChunkQueue, LateChunkRejectKeepsOldChunkWhileItLasts) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kReject);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(2, meta(2, 2, 3)).ok());
  const PollResult p = r.pollFromRT(5, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kLate);
  EXPECT_EQ(r.current().seq, 1U);
  EXPECT_EQ(r.pollFromRT(6, epoch()).event, Event::kPending);  // reported once
  EXPECT_EQ(r.pollFromRT(7, epoch()).event, Event::kPending);
  // The old chunk ends after step 7: the late one is better than nothing.
  const PollResult q = r.pollFromRT(8, epoch());
  EXPECT_EQ(q.event, Event::kAdopted);
  EXPECT_TRUE(q.late);
  EXPECT_EQ(r.current().seq, 2U);
}

TEST_F(ChunkQueue, InsidePrefixAdoptionIsNotLate) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kReject);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(2, meta(2, 2, 3)).ok());
  const PollResult p = r.pollFromRT(4, epoch());
  EXPECT_EQ(p.event, Event::kAdopted);
  EXPECT_FALSE(p.late);
}

TEST_F(ChunkQueue, WriterNeverOverwritesHeldOrNewestSlot) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const uint32_t held = r.current().slot;
  EXPECT_EQ(seg_->header()->hazard[0].load(), held);
  for (uint64_t tag = 2; tag < 200; ++tag) {
    const PublishResult res = pub(tag, meta(100));  // future: stays a candidate
    ASSERT_TRUE(res.ok());
    EXPECT_NE(res.slot, held);
    if (tag % 3 == 0) r.pollFromRT(1, epoch());  // candidate hazard moves around
    float row[3];
    ASSERT_EQ(r.readRowFromRT(1, row), RowStatus::kOk);
    EXPECT_EQ(row[2], pattern(1, 1, 2));  // the held chunk is intact
  }
}

TEST_F(ChunkQueue, CorruptHeaderFromAnotherWriterIsRejected) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  // A foreign writer that breaks the protocol: odd generation named by `latest`.
  auto* s = seg_->slot(2);
  s->generation.store(5);
  s->seq = 9;
  seg_->header()->latest.store((9ULL << 8) | 2);
  EXPECT_EQ(r.pollFromRT(0, epoch()).reason, RejectReason::kTorn);
  // `latest` naming a slot that does not exist.
  seg_->header()->latest.store((10ULL << 8) | 77);
  EXPECT_EQ(r.pollFromRT(0, epoch()).reason, RejectReason::kBadSlot);
  // Wrong dims / too many rows in an otherwise complete slot.
  s->generation.store(6);
  s->seq = 11;
  s->dims = 4;
  s->rows = 8;
  s->epoch = epoch();
  seg_->header()->latest.store((11ULL << 8) | 2);
  EXPECT_EQ(r.pollFromRT(0, epoch()).reason, RejectReason::kBadDims);
  s->seq = 12;
  s->dims = 3;
  s->rows = 9;
  seg_->header()->latest.store((12ULL << 8) | 2);
  EXPECT_EQ(r.pollFromRT(0, epoch()).reason, RejectReason::kTooManyRows);
  EXPECT_FALSE(r.current().valid());
}

TEST_F(ChunkQueue, NonFiniteRowWrittenBehindTheWritersBackIsNeverReturned) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  seg_->slotRows(r.current().slot)[3 * 3 + 1] = std::nanf("");
  float row[3];
  EXPECT_EQ(r.readRowFromRT(3, row), RowStatus::kNonFinite);
  EXPECT_EQ(r.readRowFromRT(2, row), RowStatus::kOk);
}

TEST_F(ChunkQueue, GenerationChangeUnderTheReaderIsDetected) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(1, meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  seg_->slot(r.current().slot)->generation.fetch_add(1);
  float row[3];
  EXPECT_EQ(r.readRowFromRT(0, row), RowStatus::kTorn);
}

TEST_F(ChunkQueue, SecondLiveWriterIsRefusedAndLeaseIsReleased) {
  const uint64_t first = writer_->token();
  auto second = ChunkWriter::attach(*seg_);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find("writer lease is held by pid " + std::to_string(getpid())),
            std::string::npos)
      << second.error();
  EXPECT_EQ(seg_->header()->lease_token.load(), first);  // a refused attach changes nothing
  writer_.reset();
  EXPECT_EQ(seg_->header()->lease_token.load(), 0U);
  auto third = ChunkWriter::attach(*seg_);
  ASSERT_TRUE(third.ok()) << third.error();
  // The failed attempt drew no token either: tokens are acquisitions.
  EXPECT_EQ(seg_->header()->lease_count.load(), 2U);
  EXPECT_EQ(third.value().token(), 2U);
  EXPECT_NE(third.value().token(), first);
}

TEST_F(ChunkQueue, PublishWithoutLeaseIsRejected) {
  // Another writer took the lease (e.g. after our heartbeat went stale).
  const uint64_t mine = writer_->token();
  seg_->header()->lease_token.store(mine + 7);
  const PublishResult r = pub(1, meta(0));
  EXPECT_EQ(r.reason, RejectReason::kNoLease);
  EXPECT_FALSE(writer_->heartbeat());
  EXPECT_EQ(
      seg_->telemetry()->publish_rejected[static_cast<uint32_t>(RejectReason::kNoLease)].load(),
      1U);
  seg_->header()->lease_token.store(mine);
}

TEST(ShmSegmentTest, NamedSegmentRoundTripAndLayoutChecks) {
  const std::string name = drift::test::uniqueShmName("seg");
  auto spec = smallSpec(8, 3, 4);
  auto owner = ShmSegment::create(name, spec, {0600, ""});
  ASSERT_TRUE(owner.ok()) << owner.error();
  struct stat st {};
  ASSERT_EQ(stat(("/dev/shm" + name).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600U);  // no group/world access
  auto ro = ShmSegment::open(name, false, &spec);
  ASSERT_TRUE(ro.ok()) << ro.error();
  EXPECT_EQ(ro->horizon(), 8U);
  auto other = smallSpec(16, 3, 4);
  auto mismatch = ShmSegment::open(name, false, &other);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.error().find("H=8"), std::string::npos) << mismatch.error();
  // A different layout version is refused with a clear error, never read as garbage.
  owner->header()->layout_version = 99;
  auto bad = ShmSegment::open(name, false);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("layout version 99"), std::string::npos) << bad.error();
  owner->header()->layout_version = kLayoutVersion;
  owner->header()->magic = 1;
  auto bad2 = ShmSegment::open(name, false);
  ASSERT_FALSE(bad2.ok());
  EXPECT_NE(bad2.error().find("bad magic"), std::string::npos);
  owner->header()->magic = kSegmentMagic;
  // A live owner's segment cannot be replaced by a second daemon... (same pid: replaced).
  auto again = ShmSegment::create(name, spec, {0600, ""});
  EXPECT_TRUE(again.ok()) << again.error();
  owner = std::move(again);
}

TEST(ShmSegmentTest, WorldAccessAndMissingGroupAreRefused) {
  const std::string name = drift::test::uniqueShmName("perm");
  auto w = ShmSegment::create(name, smallSpec(), {0606, ""});
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("world"), std::string::npos);
  auto g = ShmSegment::create(name, smallSpec(), {0660, "no-such-group-drift"});
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().find("no-such-group-drift"), std::string::npos);
  EXPECT_FALSE(ShmSegment::open(name, false).ok());  // nothing left behind
}

TEST(ShmSegmentTest, OpenMissingSegmentNamesIt) {
  auto s = ShmSegment::open("/drift-test-does-not-exist", false);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("/drift-test-does-not-exist"), std::string::npos);
}

TEST(ShmSegmentTest, TruncatedSegmentIsRefused) {
  const std::string name = drift::test::uniqueShmName("trunc");
  auto owner = ShmSegment::create(name, smallSpec(), {0600, ""});
  ASSERT_TRUE(owner.ok());
  ASSERT_EQ(truncate(("/dev/shm" + name).c_str(), 4096), 0);
  auto s = ShmSegment::open(name, false);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("bytes"), std::string::npos) << s.error();
}

}  // namespace
}  // namespace drift::rt
