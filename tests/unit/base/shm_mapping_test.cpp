// base::ShmMapping through real POSIX shm objects: create/open, exact mode, refused modes and
// groups, the existing-name policy, size checks, read-only mappings, unlink on destruction.
#include "base/shm_mapping.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>

#include "tests/unit/base/base_test_util.hpp"

namespace drift::base {
namespace {

bool nameExists(const std::string& name) {
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

TEST(BaseShmMapping, CreateOpenShareBytesAndUnlinkOnDestruction) {
  const std::string name = test::uniqueName("map");
  {
    auto owner = ShmMapping::create(name, 8192, {0600, ""}, "test object");
    ASSERT_TRUE(owner.ok()) << owner.error();
    EXPECT_TRUE(owner->owner());
    EXPECT_TRUE(owner->writable());
    EXPECT_EQ(owner->size(), 8192U);
    EXPECT_EQ(owner->base()[8191], 0) << "created zero-filled";
    std::memcpy(owner->base() + 100, "drift", 5);

    auto reader = ShmMapping::open(name, ShmAccess::kRead, "test object");
    ASSERT_TRUE(reader.ok()) << reader.error();
    EXPECT_FALSE(reader->owner());
    EXPECT_FALSE(reader->writable());
    EXPECT_EQ(reader->size(), 8192U);
    EXPECT_EQ(std::memcmp(reader->base() + 100, "drift", 5), 0);

    // Moving keeps one owner: the moved-from mapping neither unmaps nor unlinks.
    ShmMapping moved = std::move(owner.value());
    EXPECT_TRUE(moved.owner());
    EXPECT_FALSE(owner->mapped());
    EXPECT_TRUE(nameExists(name));
  }
  EXPECT_FALSE(nameExists(name)) << "the owner unlinks the name";
}

TEST(BaseShmMapping, ModeIsExactWhateverTheUmask) {
  const std::string name = test::uniqueName("mode");
  const mode_t old = ::umask(0077);
  auto m = ShmMapping::create(name, 4096, {0660, ""}, "test object");
  ::umask(old);
  ASSERT_TRUE(m.ok()) << m.error();
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  ASSERT_GE(fd, 0);
  struct stat st {};
  ASSERT_EQ(::fstat(fd, &st), 0);
  ::close(fd);
  EXPECT_EQ(st.st_mode & 0777, 0660U);
}

TEST(BaseShmMapping, WorldAccessOddBitsAndMissingGroupAreRefusedAndLeaveNothing) {
  const std::string name = test::uniqueName("perm");
  auto w = ShmMapping::create(name, 4096, {0604, ""}, "test object");
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("world access"), std::string::npos) << w.error();
  EXPECT_NE(w.error().find(name), std::string::npos) << w.error();
  auto s = ShmMapping::create(name, 4096, {04600, ""}, "test object");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("outside 0777"), std::string::npos) << s.error();
  auto g = ShmMapping::create(name, 4096, {0660, "no-such-group-drift"}, "test object");
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().find("no-such-group-drift"), std::string::npos) << g.error();
  EXPECT_FALSE(nameExists(name)) << "a failed create leaves no object behind";
}

TEST(BaseShmMapping, ExistingNameIsRefusedWithoutPolicyAndReplacedOrKeptByIt) {
  const std::string name = test::uniqueName("exist");
  auto first = ShmMapping::create(name, 4096, {0600, ""}, "test object");
  ASSERT_TRUE(first.ok()) << first.error();
  first->base()[0] = 42;

  auto refused = ShmMapping::create(name, 4096, {0600, ""}, "test object");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("already taken"), std::string::npos) << refused.error();

  std::string asked;
  auto kept = ShmMapping::create(name, 4096, {0600, ""}, "test object",
                                 [&](const std::string& n) -> Result<void> {
                                   asked = n;
                                   return makeError("kept: in use");
                                 });
  ASSERT_FALSE(kept.ok());
  EXPECT_EQ(asked, name);
  EXPECT_EQ(kept.error(), "kept: in use");
  EXPECT_EQ(first->base()[0], 42) << "a refused create does not touch the object";

  auto replaced = ShmMapping::create(name, 8192, {0600, ""}, "test object",
                                     [](const std::string&) -> Result<void> { return {}; });
  ASSERT_TRUE(replaced.ok()) << replaced.error();
  EXPECT_EQ(replaced->size(), 8192U);
  EXPECT_EQ(replaced->base()[0], 0) << "a fresh object, not the old one";
  EXPECT_EQ(first->base()[0], 42) << "the old mapping stays valid for its holder";
}

TEST(BaseShmMapping, OpenRefusesMissingEmptyAndTooSmallObjects) {
  const std::string missing = test::uniqueName("missing");
  auto m = ShmMapping::open(missing, ShmAccess::kRead, "test object");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find(missing), std::string::npos) << m.error();
  EXPECT_NE(m.error().find("No such file"), std::string::npos) << m.error();

  // A foreign object of 10 bytes: too small for a 64-byte header.
  const std::string small = test::uniqueName("small");
  const int fd = ::shm_open(small.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  auto empty = ShmMapping::open(small, ShmAccess::kRead, "test object");
  ASSERT_FALSE(empty.ok()) << "a zero-length object cannot be mapped";
  ASSERT_EQ(::ftruncate(fd, 10), 0);
  ::close(fd);
  auto tiny = ShmMapping::open(small, ShmAccess::kRead, "test object", 64);
  ASSERT_FALSE(tiny.ok());
  EXPECT_NE(tiny.error().find("is 10 bytes, too small for its 64-byte header"), std::string::npos)
      << tiny.error();
  auto fine = ShmMapping::open(small, ShmAccess::kWrite, "test object", 10);
  ASSERT_TRUE(fine.ok()) << fine.error();
  EXPECT_EQ(fine->size(), 10U);
  ::shm_unlink(small.c_str());
}

TEST(BaseShmMapping, ReadOnlyMappingCannotWrite) {
  const std::string name = test::uniqueName("ro");
  auto owner = ShmMapping::create(name, 4096, {0600, ""}, "test object");
  ASSERT_TRUE(owner.ok()) << owner.error();
  auto reader = ShmMapping::open(name, ShmAccess::kRead, "test object");
  ASSERT_TRUE(reader.ok()) << reader.error();
  // A write through the read-only mapping faults: observe it in a child process.
  const pid_t child = ::fork();
  if (child == 0) {
    reader->base()[0] = 1;
    ::_exit(0);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(child, &st, 0), child);
  ASSERT_TRUE(WIFSIGNALED(st));
  EXPECT_EQ(WTERMSIG(st), SIGSEGV);
  EXPECT_EQ(owner->base()[0], 0);
}

TEST(BaseShmMapping, AnonymousMappingIsSharedAcrossFork) {
  auto m = ShmMapping::anonymous(4096, "test object");
  ASSERT_TRUE(m.ok()) << m.error();
  EXPECT_FALSE(m->owner());
  EXPECT_EQ(m->name(), "<anonymous>");
  const pid_t child = ::fork();
  if (child == 0) {
    m->base()[7] = 9;
    ::_exit(0);
  }
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);
  EXPECT_EQ(m->base()[7], 9);
  EXPECT_FALSE(ShmMapping::anonymous(0, "test object").ok());
}

}  // namespace
}  // namespace drift::base
