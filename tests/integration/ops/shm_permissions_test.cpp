// Permissions of the shm segment of a running driftd: the configured mode, never world
// access, the configured group; and the driftctl permission model for users other than the
// daemon's (run as root only: the test drops to `nobody` with setpriv).
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>

#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

struct stat statShm(const std::string& name) {
  struct stat st {};
  EXPECT_EQ(::stat(("/dev/shm" + name).c_str(), &st), 0) << "/dev/shm" << name;
  return st;
}

TEST(ShmPermissions, DefaultSegmentIsOwnerOnly) {
  Daemon d("perm-default");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const struct stat st = statShm(d.shm());
  EXPECT_EQ(st.st_mode & 07777, 0600U);
  EXPECT_EQ(st.st_uid, ::geteuid());
}

TEST(ShmPermissions, ConfiguredModeIsAppliedDespiteTheUmask) {
  const mode_t old = ::umask(0077);  // inherited by driftd: must not narrow 0640
  Daemon d("perm-0640", {{"mode: 0600", "mode: 0640"}});
  ::umask(old);
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const struct stat st = statShm(d.shm());
  EXPECT_EQ(st.st_mode & 07777, 0640U);
  EXPECT_EQ(st.st_mode & 0007, 0U) << "the segment must never give world access";
}

TEST(ShmPermissions, WorldAccessIsRefusedAtConfigLoad) {
  TempDir dir("perm-world");
  writeSimConfig(dir.file("c.yaml"), {{"mode: 0600", "mode: 0666"}});
  const RunResult r = run({driftdPath(), "--config", dir.file("c.yaml"), "--check-config"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("queue.mode"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("world access"), std::string::npos) << r.err;
}

// The permission model of docs/operations.md, with real users: `nobody` in the segment's group
// observes (group read) and estops (group write); without the group it cannot even read; with
// a read-only group mode it observes but cannot write the mailbox.
class ShmUsers : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to run driftctl as another user";
    if (!fileExists("/usr/bin/setpriv")) GTEST_SKIP() << "setpriv (util-linux) not installed";
    const group* g = ::getgrnam("nogroup");
    if (g == nullptr) GTEST_SKIP() << "no 'nogroup' group on this system";
    gid_ = g->gr_gid;
  }
  RunResult asNobody(const Daemon& d, const std::string& gid, const std::string& cmd) {
    return run({"/usr/bin/setpriv", "--reuid=65534", "--regid=" + gid, "--clear-groups",
                driftctlPath(), "--shm-name", d.shm(), cmd});
  }
  gid_t gid_ = 0;
};

TEST_F(ShmUsers, GroupMembersObserveAndEstopOthersCannotOpen) {
  Daemon d("perm-group", {{"mode: 0600", "mode: 0660\n  group: nogroup"}});
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const struct stat st = statShm(d.shm());
  EXPECT_EQ(st.st_mode & 07777, 0660U);
  EXPECT_EQ(st.st_gid, gid_);

  const RunResult status = asNobody(d, std::to_string(gid_), "status");
  EXPECT_EQ(status.code, 0) << status.out << status.err;
  EXPECT_NE(status.out.find("state      active"), std::string::npos) << status.out;

  const RunResult outsider = asNobody(d, "1", "status");  // group 'daemon', not the segment's
  EXPECT_EQ(outsider.code, 1) << outsider.out;
  EXPECT_NE(outsider.err.find("Permission denied"), std::string::npos) << outsider.err;

  const RunResult estop = asNobody(d, std::to_string(gid_), "estop");
  EXPECT_EQ(estop.code, 0) << estop.out << estop.err;
  EXPECT_NE(estop.out.find("e-stop latched"), std::string::npos);
}

TEST_F(ShmUsers, ReadOnlyGroupObservesButCannotWriteTheMailbox) {
  Daemon d("perm-ro", {{"mode: 0600", "mode: 0640\n  group: nogroup"}});
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const RunResult stats = asNobody(d, std::to_string(gid_), "stats");
  EXPECT_EQ(stats.code, 0) << stats.err;
  EXPECT_NE(stats.out.find("lifecycle active"), std::string::npos) << stats.out;
  const RunResult estop = asNobody(d, std::to_string(gid_), "estop");
  EXPECT_EQ(estop.code, 1);
  EXPECT_NE(estop.err.find("need group write access"), std::string::npos) << estop.err;
  // Nothing was latched.
  const RunResult after = d.ctl({"stats"});
  EXPECT_NE(after.out.find("lifecycle active"), std::string::npos) << after.out;
}

}  // namespace
}  // namespace drift::ops_test
