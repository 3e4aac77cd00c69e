// Incremental chunk validation: a chunk the executor does not need yet is validated one slice
// per tick (kValidateValuesPerTick values), its verdict cached for its (slot, generation); a
// chunk needed at once is validated in full; a slot rewritten after (part of) its validation
// is refused, never executed. The rewrites come from a forked process that does not hold the
// lease, through the shm wire format.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "rt/chunk_queue.hpp"
#include "tests/unit/rt/queue_fixture.hpp"

namespace drift::rt {
namespace {

using test::meta;
using test::patternRows;
using Event = PollResult::Event;

constexpr uint32_t kH = 8;
constexpr uint32_t kD = 1024;
// Rows judged per tick: 2048 / 1024 = 2, so a full chunk takes kSlices polls.
constexpr uint32_t kRowsPerTick = kValidateValuesPerTick / kD;
constexpr uint32_t kSlices = kH / kRowsPerTick;
static_assert(kRowsPerTick == 2 && kSlices == 4);

class IncrementalValidation : public ::testing::Test {
 protected:
  void SetUp() override {
    SegmentSpec sp = test::smallSpec(kH, kD, 4);
    sp.joints = 0;
    auto s = ShmSegment::createAnonymous(sp);
    ASSERT_TRUE(s.ok());
    seg_.emplace(std::move(s.value()));
    auto w = ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    writer_.emplace(std::move(w.value()));
  }
  uint64_t epoch() const { return seg_->header()->epoch.load(); }
  PublishResult pub(const std::vector<float>& rows, const ChunkMeta& m) {
    return writer_->publish(m, rows, kH, {});
  }
  // A writer off the protocol: rewrites row `row` of `slot` with NaN under the seqlock (odd,
  // write, even) from another process, without a lease and without touching `latest`.
  void rogueRewrite(uint32_t slot, uint32_t row) {
    const pid_t child = fork();
    if (child == 0) {
      SlotHeader* s = seg_->slot(slot);
      const uint64_t g = s->generation.load();
      s->generation.store(g + 1);
      seg_->slotRows(slot)[static_cast<size_t>(row) * kD] = std::numeric_limits<float>::quiet_NaN();
      s->generation.store(g + 2);
      _exit(0);
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  std::optional<ShmSegment> seg_;
  std::optional<ChunkWriter> writer_;
};

TEST_F(IncrementalValidation, ChunkPublishedAheadIsJudgedSliceBySliceBeforeItsStart) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  // The writer refuses a non-finite row: a process off the protocol puts it there.
  const PublishResult bad = pub(patternRows(1, kH, kD), meta(10));
  ASSERT_TRUE(bad.ok());
  rogueRewrite(bad.slot, kH - 1);
  // The bad value is in the last slice: the first kSlices - 1 polls cannot know it yet.
  for (int64_t k = 0; k + 1 < kSlices; ++k)
    EXPECT_EQ(r.pollFromRT(k, epoch()).event, Event::kPending) << k;
  const PollResult p = r.pollFromRT(kSlices - 1, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNonFinite);
  EXPECT_FALSE(r.current().valid());

  // A good one is adopted at its start step, with nothing left to judge on that tick.
  ASSERT_TRUE(pub(patternRows(2, kH, kD), meta(10)).ok());
  for (int64_t k = 4; k < 10; ++k)
    EXPECT_EQ(r.pollFromRT(k, epoch()).event, Event::kPending) << k;
  const PollResult a = r.pollFromRT(10, epoch());
  EXPECT_EQ(a.event, Event::kAdopted);
  EXPECT_EQ(a.delay, 0);
  std::vector<float> row(kD);
  ASSERT_EQ(r.readRowFromRT(12, row.data()), RowStatus::kOk);
  EXPECT_EQ(row[7], test::pattern(2, 2, 7));
}

TEST_F(IncrementalValidation, ChunkNeededAtOnceIsJudgedWholeOnItsFirstPoll) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  const PublishResult bad = pub(patternRows(1, kH, kD), meta(0));
  ASSERT_TRUE(bad.ok());
  rogueRewrite(bad.slot, kH - 1);
  const PollResult p = r.pollFromRT(0, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNonFinite);
  ASSERT_TRUE(pub(patternRows(2, kH, kD), meta(0)).ok());
  EXPECT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
}

TEST_F(IncrementalValidation, RowsRewrittenAfterAPartialVerdictAreRefused) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(patternRows(1, kH, kD), meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const PublishResult next = pub(patternRows(2, kH, kD), meta(6));
  ASSERT_TRUE(next.ok());
  ASSERT_EQ(r.pollFromRT(1, epoch()).event, Event::kPending);  // rows 0, 1 judged
  rogueRewrite(next.slot, 0);                                  // a judged row turns NaN
  const PollResult p = r.pollFromRT(2, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kTorn);
  for (int64_t k = 3; k < 8; ++k)
    EXPECT_NE(r.pollFromRT(k, epoch()).event, Event::kAdopted) << k;
  EXPECT_EQ(r.current().seq, 1U);  // the held chunk keeps running
}

TEST_F(IncrementalValidation, SlotRepublishedAfterAFullVerdictVoidsTheCachedVerdict) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(patternRows(1, kH, kD), meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const PublishResult next = pub(patternRows(2, kH, kD), meta(7));
  ASSERT_TRUE(next.ok());
  for (int64_t k = 1; k <= kSlices; ++k)
    ASSERT_EQ(r.pollFromRT(k, epoch()).event, Event::kPending) << k;  // fully judged: clean
  rogueRewrite(next.slot, 3);
  // Refused on the next poll, before its start step: the slot's generation moved on.
  const PollResult p = r.pollFromRT(6, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kTorn);
  EXPECT_EQ(r.current().seq, 1U);
}

TEST_F(IncrementalValidation, CommittedPrefixCopyIsAdoptedAfterItsSlicesWithItsArrivalDelay) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(patternRows(1, kH, kD), meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  // Planned at k0 = 1 from an observation at step 1, arriving at step 2; rows 0..6 committed
  // (bit for bit the held chunk's rows 1..7), the last one new.
  std::vector<float> next(static_cast<size_t>(kH) * kD);
  const std::vector<float> held = patternRows(1, kH, kD);
  std::copy(held.begin() + kD, held.end(), next.begin());
  for (uint32_t j = 0; j < kD; ++j)
    next[static_cast<size_t>(kH - 1) * kD + j] = test::pattern(3, 0, j);
  ASSERT_TRUE(pub(next, meta(1, 1, 7, 1)).ok());
  std::vector<float> row(kD);
  // Deferring runs the held chunk's rows, which are the committed ones.
  for (int64_t k = 2; k < 2 + kSlices; ++k) {
    EXPECT_EQ(r.pollFromRT(k, epoch()).event, Event::kPending) << k;
    EXPECT_EQ(r.current().seq, 1U);
  }
  const PollResult a = r.pollFromRT(2 + kSlices, epoch());
  ASSERT_EQ(a.event, Event::kAdopted);
  EXPECT_EQ(a.delay, 1);  // arrival at step 2, observation at step 1
  EXPECT_FALSE(a.late);
  EXPECT_EQ(a.seam_pos, 0.0f);
  EXPECT_EQ(r.current().seq, 2U);
  ASSERT_EQ(r.readRowFromRT(7, row.data()), RowStatus::kOk);
  EXPECT_EQ(row[9], test::pattern(1, 7, 9));  // committed
  ASSERT_EQ(r.readRowFromRT(8, row.data()), RowStatus::kOk);
  EXPECT_EQ(row[9], test::pattern(3, 0, 9));  // generated
}

TEST_F(IncrementalValidation, ChunkThatDiffersFromTheHeldRowsIsNotDeferred) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  ASSERT_TRUE(pub(patternRows(1, kH, kD), meta(0)).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  ASSERT_TRUE(pub(patternRows(2, kH, kD), meta(1, 1, 7, 1)).ok());
  const PollResult a = r.pollFromRT(2, epoch());
  EXPECT_EQ(a.event, Event::kAdopted);
  EXPECT_GT(a.seam_pos, 0.0f);
  EXPECT_EQ(a.delay, 1);
}

}  // namespace
}  // namespace drift::rt
