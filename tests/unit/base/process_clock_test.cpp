// base::processAlive / processName / runsSameExecutable with real child processes; the clocks;
// FNV-1a and alignUp against known values; the word seqlock copies.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstring>
#include <ctime>

#include "base/clock.hpp"
#include "base/hash.hpp"
#include "base/process.hpp"
#include "base/seqlock.hpp"

namespace drift::base {
namespace {

TEST(BaseProcess, AliveUntilReapedThenGone) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    char c;
    ::close(fds[1]);
    (void)!::read(fds[0], &c, 1);
    ::_exit(0);
  }
  ::close(fds[0]);
  const auto pid = static_cast<uint32_t>(child);
  EXPECT_TRUE(processAlive(pid));
  EXPECT_TRUE(runsSameExecutable(pid)) << "a forked child runs this test binary";
  EXPECT_EQ(processName(pid), processName(static_cast<uint32_t>(::getpid())));
  ::close(fds[1]);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);
  EXPECT_FALSE(processAlive(pid));
  EXPECT_EQ(processName(pid), "");
  EXPECT_FALSE(runsSameExecutable(pid));
}

TEST(BaseProcess, NameOfAnExecedChildIsItsProgram) {
  const pid_t child = ::fork();
  if (child == 0) {
    ::execl("/bin/sleep", "sleep", "30", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto pid = static_cast<uint32_t>(child);
  std::string name;
  for (int i = 0; i < 2000 && name != "sleep"; ++i) {  // until exec has replaced the image
    name = processName(pid);
    if (name != "sleep") ::usleep(1000);
  }
  EXPECT_EQ(name, "sleep");
  EXPECT_TRUE(processAlive(pid));
  EXPECT_FALSE(runsSameExecutable(pid));
  ::kill(child, SIGKILL);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);
}

TEST(BaseProcess, ZeroAndOutOfRangePidsAreNeverAlive) {
  EXPECT_FALSE(processAlive(0));
  // 0xFFFFFFFF would be pid_t -1, "every process": it must not be asked about at all.
  EXPECT_FALSE(processAlive(0xFFFFFFFFU));
  EXPECT_FALSE(processAlive(0x80000000U));
  EXPECT_TRUE(processAlive(static_cast<uint32_t>(::getpid())));
  EXPECT_TRUE(processAlive(1)) << "init exists (EPERM counts as alive)";
}

TEST(BaseClock, MonotonicNeverGoesBackAndMatchesTheKernelClock) {
  int64_t prev = monotonicNs();
  for (int i = 0; i < 100000; ++i) {
    const int64_t now = monotonicNs();
    ASSERT_GE(now, prev);
    prev = now;
  }
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  const int64_t after = monotonicNs();
  EXPECT_LE(toNs(ts), after);
  EXPECT_GE(toNs(ts), prev);
  // The realtime clock is the Unix epoch: after 2020-01-01 (1577836800 s).
  EXPECT_GT(realtimeNs(), 1'577'836'800LL * kNsPerSec);
}

TEST(BaseClock, TimespecRoundTripAndSleepUntil) {
  EXPECT_EQ(toNs(toTimespec(3'000'000'007LL)), 3'000'000'007LL);
  EXPECT_EQ(toTimespec(3'000'000'007LL).tv_sec, 3);
  EXPECT_EQ(toTimespec(3'000'000'007LL).tv_nsec, 7);
  const int64_t deadline = monotonicNs() + 2'000'000;
  sleepUntilMonotonicNs(deadline);
  EXPECT_GE(monotonicNs(), deadline) << "an absolute sleep never returns early";
  const int64_t past = monotonicNs() - 1'000'000'000LL;
  sleepUntilMonotonicNs(past);  // a deadline in the past returns at once
  EXPECT_GE(monotonicNs(), past);
}

TEST(BaseHash, Fnv1aAndAlignUpKnownValues) {
  // FNV-1a 64 of the eight bytes 01 00 00 00 00 00 00 00 (the word 1, least significant first).
  uint64_t h = kFnvBasis;
  const unsigned char bytes[8] = {1, 0, 0, 0, 0, 0, 0, 0};
  for (unsigned char b : bytes) {
    h ^= b;
    h *= kFnvPrime;
  }
  EXPECT_EQ(fnv1a(kFnvBasis, 1), h);
  EXPECT_NE(fnv1a(kFnvBasis, 1), fnv1a(kFnvBasis, uint64_t{1} << 56)) << "byte order matters";
  // The published FNV-1a 64 test vector: "a" -> 0xaf63dc4c8601ec8c (one byte, not a word).
  EXPECT_EQ((kFnvBasis ^ 'a') * kFnvPrime, 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(alignUp(0, 64), 0U);
  EXPECT_EQ(alignUp(1, 64), 64U);
  EXPECT_EQ(alignUp(64, 64), 64U);
  EXPECT_EQ(alignUp(4097, 4096), 8192U);
}

TEST(BaseSeqlock, WordCopiesRoundTripAndZeroPadTheLastWord) {
  std::array<std::atomic<uint64_t>, 3> words{};
  for (auto& w : words)
    w.store(~uint64_t{0});
  const char src[19] = "abcdefghijklmnopqr";  // 19 bytes: two full words and 3 bytes
  EXPECT_EQ(seqlockWords(sizeof(src)), 3U);
  storeWords(words.data(), src, sizeof(src));
  char out[19] = {};
  loadWords(out, words.data(), sizeof(out));
  EXPECT_EQ(std::memcmp(out, src, sizeof(src)), 0);
  EXPECT_EQ(words[2].load() >> 24, 0U) << "the padding bytes of the last word are zero";
  EXPECT_EQ(nextOdd(0), 1U);
  EXPECT_EQ(nextOdd(1), 3U) << "a writer killed mid-write left 1: skip past it";
  EXPECT_EQ(nextOdd(4), 5U);
}

}  // namespace
}  // namespace drift::base
