// Stress: a writer publishing as fast as it can against the executor-side reader at ~1 kHz.
// Every row the reader obtains must belong, whole, to the chunk it adopted. Runs under
// ThreadSanitizer in CI (label tsan), which also checks the happens-before edges.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "rt/chunk_queue.hpp"
#include "rt/state_board.hpp"
#include "tests/unit/rt/queue_fixture.hpp"

namespace drift::rt {
namespace {

using test::pattern;
using test::patternRows;
using test::smallSpec;

constexpr uint32_t kH = 40;
constexpr uint32_t kD = 16;

// The chunk's tag is stored in its rows; the reader checks every coordinate of every row.
bool rowMatches(const float* row, uint64_t seq, uint32_t i) {
  for (uint32_t j = 0; j < kD; ++j) {
    if (row[j] != pattern(seq, i, j)) return false;
  }
  return true;
}

TEST(QueueStress, WriterFlatOutReaderAt1kHzNeverSeesAMixedChunk) {
  auto seg = ShmSegment::createAnonymous(smallSpec(kH, kD, 4));
  ASSERT_TRUE(seg.ok());
  std::atomic<bool> stop{false};
  std::atomic<int64_t> step{0};
  std::atomic<uint64_t> published{0};
  std::thread writer([&] {
    auto w = ChunkWriter::attach(*seg);
    ASSERT_TRUE(w.ok());
    while (!stop.load(std::memory_order_relaxed)) {
      const int64_t k = step.load(std::memory_order_relaxed);
      // seq is known in advance: writer_seq + 1 (single writer).
      const uint64_t seq = seg->header()->writer_seq.load() + 1;
      ChunkMeta m;
      m.start_step = k;
      m.obs_step = k;
      const auto rows = patternRows(seq, kH, kD);
      if (w->publish(m, rows, kH, {}).ok()) published.fetch_add(1, std::memory_order_relaxed);
    }
  });
  ChunkReader reader(*seg, config::LateChunkPolicy::kAccept);
  float row[kD];
  uint64_t adoptions = 0;
  uint64_t rows_checked = 0;
  const uint64_t epoch = seg->header()->epoch.load();
  for (int tick = 0; tick < 2500; ++tick) {
    const int64_t k = tick / 2;
    step.store(k, std::memory_order_relaxed);
    seg->telemetry()->current_step.store(k, std::memory_order_relaxed);
    const PollResult p = reader.pollFromRT(k, epoch);
    ASSERT_NE(p.reason, RejectReason::kTorn);
    if (p.event == PollResult::Event::kAdopted) ++adoptions;
    const ChunkView& c = reader.current();
    if (c.covers(k)) {
      const auto i = static_cast<uint32_t>(k - c.start_step);
      ASSERT_EQ(reader.readRowFromRT(k, row), RowStatus::kOk);
      ASSERT_TRUE(rowMatches(row, c.seq, i)) << "seq " << c.seq << " row " << i;
      ++rows_checked;
      if (i + 1 < c.rows) {
        ASSERT_EQ(reader.readRowFromRT(k + 1, row), RowStatus::kOk);
        ASSERT_TRUE(rowMatches(row, c.seq, i + 1));
        ++rows_checked;
      }
    }
    usleep(tick % 4 == 0 ? 1000 : 100);  // a 1 kHz-ish reader, sometimes faster
  }
  stop.store(true);
  writer.join();
  EXPECT_GT(published.load(), 100U);
  EXPECT_GT(adoptions, 100U);
  EXPECT_GT(rows_checked, 2000U);
}

TEST(QueueStress, StateBoardReadsAreNeverTorn) {
  auto seg = ShmSegment::createAnonymous(smallSpec(8, 8, 4));
  ASSERT_TRUE(seg.ok());
  StateBoard board(seg->state());
  std::atomic<bool> stop{false};
  std::thread rt([&] {
    hal::RobotState s;
    s.joints = 8;
    double cmd[8];
    for (uint64_t t = 1; !stop.load(std::memory_order_relaxed); ++t) {
      for (uint32_t j = 0; j < 8; ++j) {
        s.position[j] = static_cast<double>(t);
        s.velocity[j] = static_cast<double>(t) * 2.0;
        s.effort[j] = -static_cast<double>(t);
        cmd[j] = static_cast<double>(t) + 0.5;
      }
      s.stamp_ns = static_cast<int64_t>(t);
      board.writeFromRT(s, cmd, t, static_cast<int64_t>(t / 10));
    }
  });
  uint64_t ok_reads = 0;
  uint64_t last_tick = 0;
  StateSnapshot snap;
  // Until enough consistent copies were checked (bounded by a generous wall-clock limit).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (ok_reads < 20000 && std::chrono::steady_clock::now() < until) {
    if (!board.read(snap)) continue;
    ++ok_reads;
    const double t = static_cast<double>(snap.tick);
    ASSERT_GE(snap.tick, last_tick);  // monotonic
    last_tick = snap.tick;
    ASSERT_EQ(snap.state.stamp_ns, static_cast<int64_t>(snap.tick));
    for (uint32_t j = 0; j < 8; ++j) {
      ASSERT_EQ(snap.state.position[j], t);
      ASSERT_EQ(snap.state.velocity[j], 2.0 * t);
      ASSERT_EQ(snap.state.effort[j], -t);
      ASSERT_EQ(snap.command[j], t + 0.5);
    }
  }
  stop.store(true);
  rt.join();
  EXPECT_GT(ok_reads, 1000U);
}

// Cross-process: a forked writer publishes into a MAP_SHARED segment and is SIGKILLed at random
// points, many times. The parent (reader) must never obtain a row that does not belong to the
// chunk it adopted, and a fresh writer must be able to take over the dead writer's lease once
// its heartbeat is older than the lease timeout (50 ms here).
ChunkWriter attachOnceExpired(ShmSegment& seg) {
  for (;;) {
    auto w = ChunkWriter::attach(seg);
    if (w.ok()) return std::move(w.value());
    usleep(2000);
  }
}

TEST(QueueStress, WriterKilledMidPublishNeverYieldsPartialChunk) {
  auto seg = ShmSegment::createAnonymous(smallSpec(kH, kD, 4));
  ASSERT_TRUE(seg.ok());
  ReaderOptions opt;
  opt.lease_timeout_ns = 50'000'000;
  ChunkReader reader(*seg, opt);
  float row[kD];
  uint64_t adoptions = 0;
  int64_t k = 0;
  for (int round = 0; round < 12; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ChunkWriter w = attachOnceExpired(*seg);  // the previous, killed writer's lease
      for (;;) {
        const int64_t now = seg->telemetry()->current_step.load();
        const uint64_t seq = seg->header()->writer_seq.load() + 1;
        ChunkMeta m;
        m.start_step = now;
        m.obs_step = now;
        const auto rows = patternRows(seq, kH, kD);
        (void)w.publish(m, rows, kH, {});
      }
    }
    // Read while it writes, then kill it at an arbitrary point of its loop.
    for (int i = 0; i < 300; ++i) {
      ++k;
      seg->telemetry()->current_step.store(k);
      const PollResult p = reader.pollFromRT(k, seg->header()->epoch.load());
      ASSERT_NE(p.reason, RejectReason::kTorn);
      if (p.event == PollResult::Event::kAdopted) ++adoptions;
      const ChunkView& c = reader.current();
      if (c.covers(k)) {
        ASSERT_EQ(reader.readRowFromRT(k, row), RowStatus::kOk);
        ASSERT_TRUE(rowMatches(row, c.seq, static_cast<uint32_t>(k - c.start_step)));
      }
      usleep(50 + (round * 37 + i * 11) % 300);
    }
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status));
    // After the kill: whatever the dead writer left, the reader only sees complete chunks.
    for (int i = 0; i < 20; ++i) {
      const PollResult p = reader.pollFromRT(k, seg->header()->epoch.load());
      ASSERT_NE(p.reason, RejectReason::kTorn);
      const ChunkView& c = reader.current();
      if (c.covers(k)) {
        ASSERT_EQ(reader.readRowFromRT(k, row), RowStatus::kOk);
        ASSERT_TRUE(rowMatches(row, c.seq, static_cast<uint32_t>(k - c.start_step)));
      }
    }
  }
  EXPECT_GT(adoptions, 12U);
  ChunkWriter w = attachOnceExpired(*seg);  // the last dead writer's lease is taken over
  const uint64_t seq = seg->header()->writer_seq.load() + 1;
  ChunkMeta m;
  m.start_step = k + 1;
  m.obs_step = k;
  ASSERT_TRUE(w.publish(m, patternRows(seq, kH, kD), kH, {}).ok());
  const PollResult p = reader.pollFromRT(k + 1, seg->header()->epoch.load());
  ASSERT_EQ(p.event, PollResult::Event::kAdopted);
  ASSERT_EQ(reader.readRowFromRT(k + 1, row), RowStatus::kOk);
  EXPECT_TRUE(rowMatches(row, seq, 0));
}

}  // namespace
}  // namespace drift::rt
