// The writer lease as the executor enforces it: chunks are written into the shm segment by
// other processes (forked children, one in its own PID namespace) through the wire format, and
// the reader adopts only those carrying the current lease token with a fresh heartbeat.
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "base/clock.hpp"
#include "rt/chunk_queue.hpp"
#include "tests/unit/rt/queue_fixture.hpp"

namespace drift::rt {
namespace {

using test::meta;
using test::patternRows;
using test::smallSpec;
using Event = PollResult::Event;

// A foreign writer that follows docs/queue.md's slot protocol but stamps `token` (which may
// not be the lease's). Returns the seq it published.
uint64_t rawPublish(ShmSegment& seg, uint64_t token, int64_t start, uint64_t tag) {
  SegmentHeader* h = seg.header();
  const uint64_t latest = h->latest.load();
  uint32_t slot = 0;
  while ((latest != 0 && slot == (latest & 0xFFU)) || slot == h->hazard[0].load() ||
         slot == h->hazard[1].load())
    ++slot;
  SlotHeader* s = seg.slot(slot);
  const uint64_t g = s->generation.load();
  s->generation.store(g % 2 == 0 ? g + 1 : g + 2);
  std::atomic_thread_fence(std::memory_order_release);
  const uint64_t seq = h->writer_seq.fetch_add(1) + 1;
  s->seq = seq;
  s->epoch = h->epoch.load();
  s->start_step = start;
  s->obs_step = start;
  s->rows = 8;
  s->dims = seg.dims();
  s->prefix_len = 0;
  s->exec_offset = 0;
  s->created_ns = base::monotonicNs();
  s->source = 99;
  s->lease_token = token;
  const auto rows = patternRows(tag, 8, seg.dims());
  std::memcpy(seg.slotRows(slot), rows.data(), rows.size() * sizeof(float));
  std::memset(seg.slotMask(slot), 1, seg.dims());
  s->generation.store(s->generation.load() + 1, std::memory_order_release);
  h->latest.store((seq << 8) | slot);
  return seq;
}

int waitChild(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

class Lease : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = ShmSegment::createAnonymous(smallSpec());  // MAP_SHARED: children write into it
    ASSERT_TRUE(s.ok()) << s.error();
    seg_.emplace(std::move(s.value()));
  }
  uint64_t epoch() const { return seg_->header()->epoch.load(); }
  std::optional<ShmSegment> seg_;
};

TEST_F(Lease, ChunksWithoutAnyLeaseAreRefused) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  int refused = 0;
  for (int i = 0; i < 16; ++i) {
    const pid_t child = fork();
    if (child == 0) {
      rawPublish(*seg_, 0, i, static_cast<uint64_t>(i));  // nobody holds the lease
      _exit(0);
    }
    ASSERT_EQ(waitChild(child), 0);
    const PollResult p = r.pollFromRT(i, epoch());
    refused += p.event == Event::kRejected && p.reason == RejectReason::kNoLease ? 1 : 0;
  }
  EXPECT_EQ(refused, 16);
  EXPECT_FALSE(r.current().valid());
}

TEST_F(Lease, RogueWriterIsRefusedWhileAnotherProcessHoldsTheLease) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  auto w = ChunkWriter::attach(*seg_);
  ASSERT_TRUE(w.ok()) << w.error();
  ASSERT_TRUE(w.value().publish(meta(0, 0), patternRows(1, 8, 3), 8, {}).ok());
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const uint64_t held_seq = r.current().seq;
  int refused = 0;
  for (int i = 0; i < 31; ++i) {
    const pid_t child = fork();
    if (child == 0) {
      // A process that believes it is the writer: its own attach is refused (fresh holder),
      // and the chunks it writes anyway carry no valid token (0 or a token of its own making).
      const bool attach_refused = !ChunkWriter::attach(*seg_).ok();
      rawPublish(*seg_, i % 2 == 0 ? 0 : 1000 + static_cast<uint64_t>(i), 1, 50);
      _exit(attach_refused ? 0 : 1);
    }
    ASSERT_EQ(waitChild(child), 0) << "a second writer got the lease from a live holder";
    ASSERT_TRUE(w.value().heartbeat());
    const PollResult p = r.pollFromRT(1, epoch());
    refused += p.event == Event::kRejected && p.reason == RejectReason::kNoLease ? 1 : 0;
  }
  EXPECT_EQ(refused, 31);
  EXPECT_EQ(r.current().seq, held_seq);  // the held chunk was never evicted
}

TEST_F(Lease, WriterInAnotherPidNamespaceDoesNotTakeALiveLease) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  auto w = ChunkWriter::attach(*seg_);
  ASSERT_TRUE(w.ok()) << w.error();
  const pid_t child = fork();
  if (child == 0) {
    // `unshare --pid --fork`: the grandchild is pid 1 of a new namespace and cannot see us.
    if (unshare(CLONE_NEWPID) != 0) _exit(errno == EPERM || errno == EINVAL ? 77 : 2);
    const pid_t inner = fork();
    if (inner == 0) {
      const uint32_t holder = seg_->header()->writer_pid.load();
      const bool holder_invisible = kill(static_cast<pid_t>(holder), 0) != 0 && errno == ESRCH;
      auto mine = ChunkWriter::attach(*seg_);
      if (mine.ok()) _exit(3);  // took a live lease
      // Writes anyway, stamping the token it would have drawn.
      rawPublish(*seg_, seg_->header()->lease_count.load() + 1, 0, 60);
      _exit(getpid() == 1 && holder_invisible ? 0 : 4);
    }
    _exit(waitChild(inner));
  }
  const int rc = waitChild(child);
  if (rc == 77) GTEST_SKIP() << "unshare(CLONE_NEWPID) is not permitted here (needs root)";
  ASSERT_EQ(rc, 0) << "3: the namespaced writer took the lease; 4: it was not isolated";
  EXPECT_EQ(seg_->header()->lease_token.load(), w.value().token());
  const PollResult p = r.pollFromRT(0, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNoLease);
  // The real holder still publishes and is adopted.
  ASSERT_TRUE(w.value().publish(meta(0, 0), patternRows(2, 8, 3), 8, {}).ok());
  EXPECT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
}

TEST_F(Lease, StoppedHolderLosesTheLeaseAndIsRefusedWhenItResumes) {
  ReaderOptions opt;
  opt.lease_timeout_ns = 200'000'000;  // 0.2 s (queue.writer_lease_timeout_s)
  ChunkReader r(*seg_, opt);
  EXPECT_EQ(seg_->header()->lease_timeout_ns.load(), opt.lease_timeout_ns);
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  if (child == 0) {
    close(ready[0]);
    auto w = ChunkWriter::attach(*seg_);
    if (!w.ok()) _exit(10);
    if (!w.value().publish(meta(0, 0), patternRows(1, 8, 3), 8, {}).ok()) _exit(11);
    const uint64_t token = w.value().token();
    const char c = 'x';
    if (write(ready[1], &c, 1) != 1) _exit(12);
    while (w.value().heartbeat())
      usleep(1000);
    // The lease moved on while we were stopped: the API refuses, and a chunk written behind
    // its back with the old token is refused by the executor.
    if (w.value().publish(meta(2, 2), patternRows(3, 8, 3), 8, {}).reason != RejectReason::kNoLease)
      _exit(13);
    rawPublish(*seg_, token, 2, 4);
    _exit(0);
  }
  close(ready[1]);
  char c = 0;
  ASSERT_EQ(read(ready[0], &c, 1), 1);
  close(ready[0]);
  ASSERT_EQ(r.pollFromRT(0, epoch()).event, Event::kAdopted);
  const uint64_t old_token = seg_->header()->lease_token.load();
  ASSERT_EQ(kill(child, SIGSTOP), 0);
  // The stopped holder's heartbeat ages past the timeout; a replacement then gets the lease.
  std::optional<ChunkWriter> next;
  for (int i = 0; i < 2000 && !next; ++i) {
    auto w = ChunkWriter::attach(*seg_);
    if (w.ok()) {
      next.emplace(std::move(w.value()));
    } else {
      usleep(5000);
    }
  }
  ASSERT_TRUE(next.has_value()) << "the stopped holder kept the lease";
  EXPECT_NE(next->token(), old_token);
  EXPECT_EQ(seg_->header()->lease_token.load(), next->token());
  ASSERT_EQ(kill(child, SIGCONT), 0);
  ASSERT_EQ(waitChild(child), 0);
  const PollResult p = r.pollFromRT(2, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNoLease);
  ASSERT_TRUE(next->publish(meta(2, 2), patternRows(5, 8, 3), 8, {}).ok());
  EXPECT_EQ(r.pollFromRT(2, epoch()).event, Event::kAdopted);
}

TEST_F(Lease, HolderThatStopsHeartbeatingIsRefused) {
  ReaderOptions opt;
  opt.lease_timeout_ns = 200'000'000;
  ChunkReader r(*seg_, opt);
  const pid_t child = fork();
  if (child == 0) {
    auto w = ChunkWriter::attach(*seg_);
    if (!w.ok()) _exit(10);
    // Publishes through the wire format with its valid token, but never heartbeats.
    rawPublish(*seg_, w.value().token(), 0, 1);
    _exit(0);  // _exit: the lease is not released
  }
  ASSERT_EQ(waitChild(child), 0);
  const int64_t stamp = seg_->header()->writer_heartbeat_ns.load();
  // Inspected within the timeout the chunk would be adopted; past it, it is refused.
  const PollResult p = r.pollFromRT(0, epoch(), stamp + opt.lease_timeout_ns + 1);
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNoLease);
  // The same chunk inspected while the heartbeat is fresh is adopted (control).
  ChunkReader fresh(*seg_, opt);
  EXPECT_EQ(fresh.pollFromRT(0, epoch(), stamp + 1).event, Event::kAdopted);
}

TEST_F(Lease, TokenChangeVoidsAWaitingCandidate) {
  ChunkReader r(*seg_, config::LateChunkPolicy::kAccept);
  {
    auto w = ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w.value().publish(meta(5, 0), patternRows(1, 8, 3), 8, {}).ok());
    EXPECT_EQ(r.pollFromRT(0, epoch()).event, Event::kPending);  // starts at step 5
  }  // released: the lease changes hands before the chunk could start
  auto w2 = ChunkWriter::attach(*seg_);
  ASSERT_TRUE(w2.ok());
  const PollResult p = r.pollFromRT(5, epoch());
  EXPECT_EQ(p.event, Event::kRejected);
  EXPECT_EQ(p.reason, RejectReason::kNoLease);
}

}  // namespace
}  // namespace drift::rt
