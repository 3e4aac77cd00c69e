#include "vision/boards/observation_board.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/support/test_config.hpp"
#include "tests/unit/vision/boards/board_fixture.hpp"

namespace drift::vision {
namespace {

using test::fillPixels;
using test::firstBadPixel;
using test::obsMeta;

ObservationBoardSpec smallSpec() {
  ObservationBoardSpec s;
  s.cameras = {"front", "wrist"};
  s.width = 32;
  s.height = 24;
  s.joints = 3;
  return s;
}

uint64_t commit(ObservationBoard& b, uint32_t cam, uint64_t expect_seq) {
  fillPixels(b.beginWrite(cam), cam, expect_seq);
  return b.commitWrite(cam, obsMeta(cam, expect_seq, b.joints()));
}

TEST(ObservationBoard, EmptyBoard) {
  auto b = ObservationBoard::createAnonymous(smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  ObservationMeta m;
  std::vector<uint8_t> px(b->pixelBytes());
  EXPECT_EQ(b->readLatest(0, m, px), BoardStatus::kEmpty);
  EXPECT_EQ(b->readLatest(1, m, {}), BoardStatus::kEmpty);
  EXPECT_EQ(b->latestFrameSeq(0), 0U);
  std::string text;
  EXPECT_EQ(b->readInstruction(text), BoardStatus::kEmpty);
  EXPECT_EQ(b->instructionSeq(), 0U);
  EXPECT_EQ(b->cameras(), 2U);
  EXPECT_EQ(b->cameraName(1), "wrist");
  EXPECT_EQ(b->cameraIndex("wrist"), 1);
  EXPECT_EQ(b->cameraIndex("side"), -1);
  EXPECT_EQ(b->pixelBytes(), 32U * 24U * 3U);
}

TEST(ObservationBoard, RoundTripIsExactAndFrameSeqCountsPerCamera) {
  auto b = ObservationBoard::createAnonymous(smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(commit(*b, 0, 1), 1U);
  EXPECT_EQ(commit(*b, 0, 2), 2U);
  EXPECT_EQ(commit(*b, 1, 1), 1U);
  std::vector<uint8_t> px(b->pixelBytes());
  ObservationMeta m;
  ASSERT_EQ(b->readLatest(0, m, px), BoardStatus::kOk);
  EXPECT_EQ(m.frame_seq, 2U);
  EXPECT_EQ(m.capture_ns, 2000);
  EXPECT_EQ(m.step, 20);
  EXPECT_EQ(m.state_ns, 1995);
  EXPECT_EQ(m.joints, 3U);
  EXPECT_EQ(m.width, 32U);
  EXPECT_EQ(m.height, 24U);
  EXPECT_EQ(m.q[0], 2.0);
  EXPECT_EQ(m.q[2], 2.5);
  EXPECT_EQ(m.q[3], 0.0);
  EXPECT_EQ(firstBadPixel(px, 0, 2), -1);
  ASSERT_EQ(b->readLatest(1, m, px), BoardStatus::kOk);
  EXPECT_EQ(m.frame_seq, 1U);
  EXPECT_EQ(m.capture_ns, 1001);
  EXPECT_EQ(firstBadPixel(px, 1, 1), -1);
  // Meta only.
  ObservationMeta m2;
  ASSERT_EQ(b->readLatest(0, m2, {}), BoardStatus::kOk);
  EXPECT_EQ(m2.frame_seq, 2U);
  EXPECT_EQ(b->latestFrameSeq(0), 2U);
  EXPECT_EQ(b->latestFrameSeq(1), 1U);
}

TEST(ObservationBoard, BadArgumentsAreRefused) {
  auto b = ObservationBoard::createAnonymous(smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_TRUE(b->beginWrite(2).empty());
  EXPECT_EQ(b->commitWrite(2, obsMeta(2, 1, 3)), 0U);
  EXPECT_EQ(b->commitWrite(0, obsMeta(0, 1, 4)), 0U);  // more joints than the board
  EXPECT_EQ(b->latestFrameSeq(0), 0U);
  ObservationMeta m;
  std::vector<uint8_t> small(b->pixelBytes() - 1);
  commit(*b, 0, 1);
  EXPECT_EQ(b->readLatest(0, m, small), BoardStatus::kBadArgument);
  EXPECT_EQ(b->readLatest(7, m, {}), BoardStatus::kBadArgument);
  EXPECT_EQ(b->latestFrameSeq(9), 0U);
}

// The writer fills the buffer `latest` does not name: one new frame leaves the front buffer
// (the one a slow reader may be copying) untouched; only the second one rewrites it.
TEST(ObservationBoard, DoubleBufferLeavesTheFrontBufferAloneForOneFrame) {
  auto b = ObservationBoard::createAnonymous(smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  const auto* h = reinterpret_cast<const ObsHeader*>(b->rawBase());
  auto buf = [&](uint64_t i) {
    return reinterpret_cast<const ObsBufferHeader*>(b->rawBase() + h->cameras_offset +
                                                    h->buffer_offset + i * h->buffer_stride);
  };
  const auto* ctl = reinterpret_cast<const ObsCameraControl*>(b->rawBase() + h->cameras_offset);
  commit(*b, 0, 1);
  EXPECT_EQ(ctl->latest.load(), (1U << 1) | 0U);
  const uint64_t g0 = buf(0)->gen.load();
  EXPECT_EQ(g0, 2U);
  commit(*b, 0, 2);
  EXPECT_EQ(ctl->latest.load(), (2U << 1) | 1U);
  EXPECT_EQ(buf(0)->gen.load(), g0);  // front buffer of frame 1 untouched
  EXPECT_EQ(buf(0)->frame_seq.load(), 1U);
  commit(*b, 0, 3);
  EXPECT_EQ(ctl->latest.load(), (3U << 1) | 0U);
  EXPECT_EQ(buf(0)->gen.load(), g0 + 2);
  EXPECT_EQ(buf(1)->gen.load(), 2U);
}

TEST(ObservationBoard, Instruction) {
  auto b = ObservationBoard::createAnonymous(smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  ASSERT_EQ(b->writeInstruction("pick up the red cube"), BoardStatus::kOk);
  std::string text;
  uint64_t seq = 0;
  ASSERT_EQ(b->readInstruction(text, &seq), BoardStatus::kOk);
  EXPECT_EQ(text, "pick up the red cube");
  EXPECT_EQ(seq, 1U);
  const std::string full(kInstructionCapacity, 'x');
  ASSERT_EQ(b->writeInstruction(full), BoardStatus::kOk);
  ASSERT_EQ(b->readInstruction(text, &seq), BoardStatus::kOk);
  EXPECT_EQ(text, full);
  EXPECT_EQ(seq, 2U);
  EXPECT_EQ(b->writeInstruction(full + "y"), BoardStatus::kBadArgument);
  ASSERT_EQ(b->writeInstruction(""), BoardStatus::kOk);
  ASSERT_EQ(b->readInstruction(text, &seq), BoardStatus::kOk);
  EXPECT_EQ(text, "");
  EXPECT_EQ(seq, 3U);
  EXPECT_EQ(b->instructionSeq(), 3U);
  b->beat(12345);
  EXPECT_EQ(b->heartbeatNs(), 12345);
}

TEST(ObservationBoard, SpecIsValidated) {
  auto s = smallSpec();
  s.cameras = {"a", "b", "c", "d", "e", "f", "g", "h", "i"};
  EXPECT_FALSE(ObservationBoard::createAnonymous(s).ok());
  s = smallSpec();
  s.cameras = {std::string(32, 'n')};
  auto r = ObservationBoard::createAnonymous(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("1..31 characters"), std::string::npos) << r.error();
  s.cameras = {std::string(31, 'n')};
  EXPECT_TRUE(ObservationBoard::createAnonymous(s).ok());
  s.cameras = {"front", "front"};
  r = ObservationBoard::createAnonymous(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("twice"), std::string::npos) << r.error();
  s = smallSpec();
  s.width = 0;
  EXPECT_FALSE(ObservationBoard::createAnonymous(s).ok());
  s = smallSpec();
  s.joints = config::kMaxJoints + 1;
  EXPECT_FALSE(ObservationBoard::createAnonymous(s).ok());
  s = smallSpec();
  s.cameras.clear();
  EXPECT_FALSE(ObservationBoard::createAnonymous(s).ok());
}

TEST(ObservationBoard, NamedBoardReadersAndWriters) {
  const std::string name = drift::test::uniqueShmName("obs");
  auto w = ObservationBoard::create(name, smallSpec());
  ASSERT_TRUE(w.ok()) << w.error();
  struct stat st {};
  ASSERT_EQ(::stat(("/dev/shm" + name).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0600U);
  commit(*w, 1, 1);
  ASSERT_EQ(w->writeInstruction("stack"), BoardStatus::kOk);
  auto spec = smallSpec();
  auto r = ObservationBoard::open(name, BoardAccess::kRead, &spec);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->writable());
  EXPECT_TRUE(r->beginWrite(0).empty());
  EXPECT_EQ(r->writeInstruction("no"), BoardStatus::kBadArgument);
  ObservationMeta m;
  std::vector<uint8_t> px(r->pixelBytes());
  ASSERT_EQ(r->readLatest(1, m, px), BoardStatus::kOk);
  EXPECT_EQ(firstBadPixel(px, 1, 1), -1);
  std::string text;
  ASSERT_EQ(r->readInstruction(text), BoardStatus::kOk);
  EXPECT_EQ(text, "stack");
  spec.width = 64;
  auto bad = ObservationBoard::open(name, BoardAccess::kRead, &spec);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("expected"), std::string::npos) << bad.error();
}

TEST(ObservationBoard, PermissionsAndGroup) {
  const std::string name = drift::test::uniqueShmName("obsperm");
  BoardCreateOptions o;
  o.mode = 0606;
  auto r = ObservationBoard::create(name, smallSpec(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("world"), std::string::npos) << r.error();
  o.mode = 0640;
  r = ObservationBoard::create(name, smallSpec(), o);
  ASSERT_TRUE(r.ok()) << r.error();
  struct stat st {};
  ASSERT_EQ(::stat(("/dev/shm" + name).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0640U);
  const std::string name2 = drift::test::uniqueShmName("obsgrp");
  o.group = "no-such-group-drift";
  auto g = ObservationBoard::create(name2, smallSpec(), o);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().find("does not exist"), std::string::npos) << g.error();
  EXPECT_NE(::access(("/dev/shm" + name2).c_str(), F_OK), 0);  // removed again
}

TEST(ObservationBoard, LiveOwnerIsRefusedDeadOwnerReplaced) {
  const std::string name = drift::test::uniqueShmName("obsown");
  auto first = ObservationBoard::create(name, smallSpec());
  ASSERT_TRUE(first.ok()) << first.error();
  commit(*first, 0, 1);
  test::RawShm raw(name);
  ASSERT_NE(raw.base(), nullptr);
  auto* pre = raw.at<BoardPrefix>(0);
  // A live owner (a child that waits on a pipe until we let it go).
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t live = ::fork();
  if (live == 0) {
    char c;
    ::close(fds[1]);
    (void)!::read(fds[0], &c, 1);
    ::_exit(0);
  }
  ::close(fds[0]);
  pre->owner_pid = static_cast<uint32_t>(live);
  auto again = ObservationBoard::create(name, smallSpec());
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("running process (pid " + std::to_string(live) + ")"),
            std::string::npos)
      << again.error();
  ::close(fds[1]);
  ASSERT_EQ(::waitpid(live, nullptr, 0), live);
  // Now the owner is dead: the board is replaced (fresh, empty).
  auto replaced = ObservationBoard::create(name, smallSpec());
  ASSERT_TRUE(replaced.ok()) << replaced.error();
  ObservationMeta m;
  EXPECT_EQ(replaced->readLatest(0, m, {}), BoardStatus::kEmpty);
  EXPECT_EQ(reinterpret_cast<const BoardPrefix*>(replaced->rawBase())->owner_pid,
            static_cast<uint32_t>(::getpid()));
}

TEST(ObservationBoard, OpenNamesTheCauseOfABadHeader) {
  const std::string name = drift::test::uniqueShmName("obshdr");
  auto b = ObservationBoard::create(name, smallSpec());
  ASSERT_TRUE(b.ok()) << b.error();
  const size_t bytes = b->bytes();
  auto openError = [&]() {
    auto r = ObservationBoard::open(name);
    return r.ok() ? std::string("(opened)") : r.error();
  };
  auto expectError = [&](const std::string& what) {
    const std::string e = openError();
    EXPECT_NE(e.find(what), std::string::npos) << e;
    EXPECT_NE(e.find(name), std::string::npos) << e;
  };
  EXPECT_EQ(openError(), "(opened)");
  {
    test::RawShm raw(name);
    auto* h = raw.at<ObsHeader>(0);
    h->prefix.magic ^= 1;
    expectError("bad magic");
    h->prefix.magic = kFeatureMagic;
    expectError("is a feature board");
    h->prefix.magic = kObservationMagic;
    h->prefix.version = 2;
    expectError("layout version 2, this build speaks version 1");
    h->prefix.version = kBoardLayoutVersion;
    h->prefix.header_bytes = 448;
    expectError("header is 448 bytes");
    h->prefix.header_bytes = sizeof(ObsHeader);
    h->prefix.ready.store(0);
    expectError("not initialised");
    h->prefix.ready.store(1);
    h->width = 33;  // geometry no longer matches sizes/hash
    expectError("layout hash/sizes/offsets differ");
    h->width = 32;
    h->buffer_stride += 64;
    expectError("layout hash/sizes/offsets differ");
    h->buffer_stride -= 64;
    h->cameras = 9;
    expectError("camera count 9");
    h->cameras = 2;
    std::memset(h->camera_names[1], 'x', kCameraNameBytes);
    expectError("not NUL-terminated");
    std::memcpy(h->camera_names[1], "wrist\0", 6);
    EXPECT_EQ(openError(), "(opened)");
  }
  test::truncateShm(name, bytes - 4096);
  expectError("truncated");
  test::truncateShm(name, 100);
  expectError("truncated");
  test::truncateShm(name, 10);
  expectError("too small");
  auto missing = ObservationBoard::open(drift::test::uniqueShmName("nope"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("No such file"), std::string::npos) << missing.error();
}

}  // namespace
}  // namespace drift::vision
