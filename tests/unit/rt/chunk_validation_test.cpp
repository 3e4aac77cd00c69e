// Chunk validation at adoption: a chunk outside the joint limits, with a non-finite value or a
// mask byte other than 0/1 is rejected whole, never evicts the chunk being executed, and every
// rejection is logged (rate-limited). The bad chunks come from a forked writer process through
// the shm wire format.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <vector>

#include "hal/sim/sim_robot.hpp"
#include "rt/executor.hpp"
#include "tests/support/test_config.hpp"

namespace drift::rt {
namespace {

class ChunkValidation : public ::testing::Test {
 protected:
  void SetUp() override {
    cfg_ = test::smallConfig();
    auto s = ShmSegment::createAnonymous(segmentSpecFor(cfg_));
    ASSERT_TRUE(s.ok());
    seg_.emplace(std::move(s.value()));
    sim_ = std::make_unique<hal::SimRobot>(cfg_.robot, cfg_.hal.sim, cfg_.rates.motorHz());
    ASSERT_TRUE(sim_->configure().ok());
    ASSERT_TRUE(sim_->activate().ok());
    exec_ = std::make_unique<Executor>(cfg_, *sim_, *seg_);
    exec_->attachLog(&log_);
    ASSERT_TRUE(exec_->activate().ok());
    auto w = ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    writer_.emplace(std::move(w.value()));
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      exec_->tickFromRT(tick_, 0, 0);
      exec_->noteTimingFromRT(0);
      ++tick_;
    }
  }
  int64_t step() const { return static_cast<int64_t>(tick_ / cfg_.rates.ticks_per_step); }
  static std::vector<float> flat(double v, uint32_t rows = 16) {
    return std::vector<float>(rows * 3, static_cast<float>(v));
  }
  // Runs `body` in a forked child process (the external writer) and waits for it.
  static void inChild(const std::function<void()>& body) {
    const pid_t child = fork();
    if (child == 0) {
      body();
      _exit(0);
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  // Publishes rows from a child; the writer object (and its lease token) is the fork's copy.
  void publishFromChild(std::vector<float> rows, int64_t start) {
    inChild([&] {
      ChunkMeta m;
      m.start_step = start;
      m.obs_step = start;
      if (!writer_->publish(m, rows, static_cast<uint32_t>(rows.size() / 3), {}).ok()) _exit(1);
    });
  }
  uint64_t rejected(RejectReason r) const {
    return seg_->telemetry()->rejected[static_cast<uint32_t>(r)].load();
  }
  std::vector<LogRecord> drain() {
    std::vector<LogRecord> out;
    LogRecord r;
    while (log_.popFromNonRT(r))
      if (r.event == LogEvent::kChunkRejected) out.push_back(r);
    return out;
  }

  config::Config cfg_;
  std::optional<ShmSegment> seg_;
  std::unique_ptr<hal::SimRobot> sim_;
  std::unique_ptr<Executor> exec_;
  std::optional<ChunkWriter> writer_;
  LogRing log_;
  uint64_t tick_ = 0;
};

TEST_F(ChunkValidation, AbsurdTargetsAreRejectedWholeAndTheHeldChunkContinues) {
  publishFromChild(flat(0.1, 16), 0);
  ticks(20);
  ASSERT_EQ(seg_->telemetry()->adopted.load(), 1U);
  const uint64_t held = seg_->telemetry()->current_seq.load();
  // 10 rad and 3e38 rad: finite, far outside joint c's [-1, 1] (margin 0.05).
  publishFromChild(flat(10.0, 8), step());
  ticks(10);
  publishFromChild(flat(3e38, 8), step());
  ticks(10);
  // One row of joint c at 1.06 rad (past the margin), everything else in range.
  auto one_row = flat(0.1, 8);
  one_row[5 * 3 + 2] = 1.06f;
  publishFromChild(one_row, step());
  ticks(10);
  EXPECT_EQ(rejected(RejectReason::kOutOfLimits), 3U);
  EXPECT_EQ(seg_->telemetry()->adopted.load(), 1U);
  EXPECT_EQ(seg_->telemetry()->current_seq.load(), held);
  EXPECT_EQ(seg_->telemetry()->underruns.load(), 0U);
  EXPECT_LT(sim_->trueState().position[2], 0.15);  // never driven towards the limit
}

TEST_F(ChunkValidation, RowsFasterThanTheVelocityLimitAllowsAreRejected) {
  // Joint c: velocity_max 1 rad/s, factor 10, 50 Hz -> at most 0.2 rad between rows.
  std::vector<float> fast = flat(0.0, 8);
  for (uint32_t i = 0; i < 8; ++i)
    fast[i * 3 + 2] = 0.25f * static_cast<float>(i) - 0.9f;
  publishFromChild(fast, 0);
  ticks(5);
  EXPECT_EQ(rejected(RejectReason::kOutOfLimits), 1U);
  std::vector<float> ok = fast;
  for (uint32_t i = 0; i < 8; ++i)
    ok[i * 3 + 2] = 0.15f * static_cast<float>(i) - 0.5f;
  publishFromChild(ok, step());
  ticks(5);
  EXPECT_EQ(seg_->telemetry()->adopted.load(), 1U);
}

TEST_F(ChunkValidation, BadNewestChunkNeverEvictsTheAdoptedOne) {
  publishFromChild(flat(0.1, 16), 0);
  ticks(10);
  const uint64_t held = seg_->telemetry()->current_seq.load();
  ASSERT_NE(held, 0U);
  // NaN in row 0, written behind the writer API's back (it would refuse it at publish).
  inChild([&] {
    ChunkMeta m;
    m.start_step = step();
    m.obs_step = step();
    if (!writer_->publish(m, flat(0.2, 8), 8, {}).ok()) _exit(1);
    const uint64_t latest = seg_->header()->latest.load();
    seg_->slotRows(static_cast<uint32_t>(latest & 0xFF))[0] = std::nanf("");
  });
  ticks(50);  // the held chunk covers steps 0..15; we are at step 6
  EXPECT_EQ(rejected(RejectReason::kNonFinite), 1U);
  EXPECT_EQ(seg_->telemetry()->underruns.load(), 0U);
  EXPECT_EQ(seg_->telemetry()->current_seq.load(), held);
}

TEST_F(ChunkValidation, MaskBytesMustBeZeroOrOne) {
  inChild([&] {
    ChunkMeta m;
    const std::vector<uint8_t> mask = {1, 1, 1};
    if (!writer_->publish(m, flat(0.1, 8), 8, mask).ok()) _exit(1);
    const uint64_t latest = seg_->header()->latest.load();
    seg_->slotMask(static_cast<uint32_t>(latest & 0xFF))[1] = 2;
  });
  ticks(5);
  EXPECT_EQ(rejected(RejectReason::kBadMask), 1U);
  EXPECT_EQ(seg_->telemetry()->adopted.load(), 0U);
}

TEST_F(ChunkValidation, RejectionsAreLoggedRateLimitedWithReasonSeqAndSuppressedCount) {
  std::vector<uint64_t> seqs;
  for (int i = 0; i < 9; ++i) {
    publishFromChild(flat(9.0, 8), step());
    seqs.push_back(seg_->header()->latest.load() >> 8);
    ticks(1);
  }
  EXPECT_EQ(rejected(RejectReason::kOutOfLimits), 9U);
  const auto lines = drain();
  // The 1st, 2nd, 4th and 8th rejections get a line; the suppressed ones are counted in it.
  ASSERT_EQ(lines.size(), 4U);
  const int64_t expect_seq[4] = {static_cast<int64_t>(seqs[0]), static_cast<int64_t>(seqs[1]),
                                 static_cast<int64_t>(seqs[3]), static_cast<int64_t>(seqs[7])};
  const int64_t expect_suppressed[4] = {0, 0, 1, 3};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(lines[i].a, static_cast<int64_t>(RejectReason::kOutOfLimits));
    EXPECT_EQ(lines[i].b, expect_seq[i]);
    EXPECT_EQ(lines[i].c, expect_suppressed[i]);
  }
  const std::string text = formatLogRecord(lines[3]);
  EXPECT_NE(text.find("seq " + std::to_string(seqs[7]) + " rejected: out_of_limits"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("3 more rejections"), std::string::npos) << text;
}

TEST_F(ChunkValidation, ChunksOfNoLeaseAreCountedByTheExecutor) {
  writer_.reset();  // nobody holds the lease
  inChild([&] {
    auto w = ChunkWriter::attach(*seg_);
    if (!w.ok()) _exit(1);
    ChunkMeta m;
    if (!w.value().publish(m, flat(0.1, 8), 8, {}).ok()) _exit(2);
    // The chunk is published, then the lease is released before the executor looks.
  });
  ticks(2);
  EXPECT_EQ(rejected(RejectReason::kNoLease), 1U);
  EXPECT_EQ(seg_->telemetry()->adopted.load(), 0U);
}

}  // namespace
}  // namespace drift::rt
