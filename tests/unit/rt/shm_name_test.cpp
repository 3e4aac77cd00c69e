// Shm name hygiene of ShmSegment::create (rt/shm_segment.hpp): what driftd does with a name
// that is already taken, through real shm files made by the test and real owner processes.
//   foreign file (not a drift-rt segment)        -> refused, named, never deleted
//   a live driftd's segment                       -> refused ("belongs to a running driftd")
//   a dead driftd's segment (any geometry)        -> replaced
//   owner_pid alive but another program (pid reuse) -> stale, replaced
#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "base/process.hpp"
#include "rt/shm_segment.hpp"
#include "tests/support/test_config.hpp"
#include "tests/unit/rt/queue_fixture.hpp"

namespace drift::rt {
namespace {

using test::smallSpec;

// Writes `bytes` into a new shm object `name` the way another program would.
void writeForeign(const std::string& name, const std::vector<unsigned char>& bytes) {
  const int fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  if (!bytes.empty()) {
    ASSERT_EQ(::write(fd, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  ::close(fd);
}

std::vector<unsigned char> readAll(const std::string& name) {
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd < 0) return {};
  struct stat st {};
  ::fstat(fd, &st);
  std::vector<unsigned char> out(static_cast<size_t>(st.st_size));
  if (!out.empty() && ::pread(fd, out.data(), out.size(), 0) != static_cast<ssize_t>(out.size())) {
    out.clear();
  }
  ::close(fd);
  return out;
}

// A forked child that stays alive until released (or killed); same executable as the test.
class HeldChild {
 public:
  HeldChild() {
    if (::pipe(fds_) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      char c;
      ::close(fds_[1]);
      (void)!::read(fds_[0], &c, 1);
      ::_exit(0);
    }
    ::close(fds_[0]);
  }
  ~HeldChild() { release(); }
  uint32_t pid() const { return static_cast<uint32_t>(pid_); }
  void release() {
    if (pid_ <= 0) return;
    ::close(fds_[1]);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  int fds_[2] = {-1, -1};
  pid_t pid_ = -1;
};

TEST(ShmNameHygiene, ForeignFileIsRefusedNamedAndKept) {
  const std::string name = drift::test::uniqueShmName("foreign");
  std::vector<unsigned char> junk(4096);
  for (size_t i = 0; i < junk.size(); ++i)
    junk[i] = static_cast<unsigned char>(i * 7 + 1);
  writeForeign(name, junk);
  auto r = ShmSegment::create(name, smallSpec());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("'" + name + "'"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("not a drift-rt chunk-queue segment"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("rm /dev/shm" + name), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("queue.shm_name"), std::string::npos) << r.error();
  EXPECT_EQ(readAll(name), junk) << "a foreign file is never deleted or changed";
  ::shm_unlink(name.c_str());
}

TEST(ShmNameHygiene, TooSmallAndEmptyFilesAreRefusedAndKept) {
  const std::string tiny = drift::test::uniqueShmName("tiny");
  writeForeign(tiny, std::vector<unsigned char>(10, 0xAB));
  auto r = ShmSegment::create(tiny, smallSpec());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("10-byte file"), std::string::npos) << r.error();
  EXPECT_EQ(readAll(tiny).size(), 10U);
  ::shm_unlink(tiny.c_str());

  const std::string empty = drift::test::uniqueShmName("empty");
  writeForeign(empty, {});
  auto e = ShmSegment::create(empty, smallSpec());
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("'" + empty + "'"), std::string::npos) << e.error();
  EXPECT_NE(e.error().find("rm /dev/shm" + empty), std::string::npos) << e.error();
  const int fd = ::shm_open(empty.c_str(), O_RDONLY, 0);
  EXPECT_GE(fd, 0) << "the empty file is still there";
  if (fd >= 0) ::close(fd);
  ::shm_unlink(empty.c_str());
}

TEST(ShmNameHygiene, OtherLayoutVersionOrInconsistentSizeIsRefusedAndKept) {
  const std::string name = drift::test::uniqueShmName("version");
  {
    auto seg = ShmSegment::create(name, smallSpec());
    ASSERT_TRUE(seg.ok()) << seg.error();
    seg->header()->layout_version = kLayoutVersion + 1;
    // Take the name from the owner (as if its driftd had been killed): copy the bytes into a
    // file of our own at the same name once the owner has gone.
    std::vector<unsigned char> bytes(seg->size());
    std::memcpy(bytes.data(), seg->header(), bytes.size());
    seg = ShmSegment::createAnonymous(smallSpec());  // unlinks the name
    writeForeign(name, bytes);
  }
  auto r = ShmSegment::create(name, smallSpec());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("layout version " + std::to_string(kLayoutVersion + 1)),
            std::string::npos)
      << r.error();
  EXPECT_NE(r.error().find("rm /dev/shm" + name), std::string::npos) << r.error();
  auto kept = readAll(name);
  ASSERT_GE(kept.size(), sizeof(SegmentHeader));

  // Right magic and version, but the file is shorter than its header says.
  SegmentHeader h;
  std::memcpy(static_cast<void*>(&h), kept.data(), sizeof(h));
  h.layout_version = kLayoutVersion;
  ::shm_unlink(name.c_str());
  std::vector<unsigned char> cut(sizeof(SegmentHeader) + 100);
  std::memcpy(cut.data(), &h, sizeof(h));
  writeForeign(name, cut);
  auto c = ShmSegment::create(name, smallSpec());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("disagrees with its header"), std::string::npos) << c.error();
  EXPECT_EQ(readAll(name).size(), cut.size());
  ::shm_unlink(name.c_str());
}

TEST(ShmNameHygiene, LiveDriftdIsRefusedAndItsKilledSegmentIsReplaced) {
  const std::string name = drift::test::uniqueShmName("killed");
  // The child is the "driftd": it creates the segment (same executable as this test, so it
  // counts as a driftd), reports, and waits; then it is SIGKILLed, leaving the segment behind.
  int ready[2];
  int hold[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(ready[0]);
    ::close(hold[1]);
    auto seg = ShmSegment::create(name, smallSpec(8, 3, 4));
    const char ok = seg.ok() ? 'y' : 'n';
    (void)!::write(ready[1], &ok, 1);
    char c;
    (void)!::read(hold[0], &c, 1);
    ::_exit(0);
  }
  ::close(ready[1]);
  ::close(hold[0]);
  char ok = 0;
  ASSERT_EQ(::read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, 'y');

  auto refused = ShmSegment::create(name, smallSpec(8, 3, 4));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("belongs to a running driftd (pid " + std::to_string(child) + ")"),
            std::string::npos)
      << refused.error();

  ASSERT_EQ(::kill(child, SIGKILL), 0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);
  ::close(ready[0]);
  ::close(hold[1]);
  {
    auto left = ShmSegment::open(name, false);
    ASSERT_TRUE(left.ok()) << "SIGKILL leaves the segment: " << left.error();
    EXPECT_EQ(left->header()->owner_pid, static_cast<uint32_t>(child));
  }
  // Dead owner: replaced, even with another geometry (the config changed between runs).
  auto replaced = ShmSegment::create(name, smallSpec(16, 3, 4));
  ASSERT_TRUE(replaced.ok()) << replaced.error();
  EXPECT_EQ(replaced->horizon(), 16U);
  EXPECT_EQ(replaced->header()->owner_pid, static_cast<uint32_t>(::getpid()));
}

TEST(ShmNameHygiene, LiveOwnerThatIsNotADriftdCountsAsStale) {
  const std::string name = drift::test::uniqueShmName("reused");
  // Another program now holds the recorded pid (pid reuse after the driftd died).
  const pid_t other = ::fork();
  if (other == 0) {
    ::execl("/bin/sleep", "sleep", "30", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 2000 && base::processName(static_cast<uint32_t>(other)) != "sleep"; ++i)
    ::usleep(1000);
  ASSERT_EQ(base::processName(static_cast<uint32_t>(other)), "sleep");

  auto first = ShmSegment::create(name, smallSpec());
  ASSERT_TRUE(first.ok()) << first.error();
  first->header()->owner_pid = static_cast<uint32_t>(other);
  auto replaced = ShmSegment::create(name, smallSpec());
  EXPECT_TRUE(replaced.ok()) << replaced.error();
  if (replaced.ok()) {
    EXPECT_EQ(replaced->header()->owner_pid, static_cast<uint32_t>(::getpid()));
  }
  ::kill(other, SIGKILL);
  ::waitpid(other, nullptr, 0);
}

TEST(ShmNameHygiene, LiveSameProgramOwnerIsRefusedAndReplacedOnceItExits) {
  const std::string name = drift::test::uniqueShmName("held");
  auto first = ShmSegment::create(name, smallSpec());
  ASSERT_TRUE(first.ok()) << first.error();
  HeldChild holder;
  first->header()->owner_pid = holder.pid();
  auto refused = ShmSegment::create(name, smallSpec());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("pid " + std::to_string(holder.pid())), std::string::npos)
      << refused.error();
  holder.release();
  auto replaced = ShmSegment::create(name, smallSpec());
  EXPECT_TRUE(replaced.ok()) << replaced.error();
}

}  // namespace
}  // namespace drift::rt
