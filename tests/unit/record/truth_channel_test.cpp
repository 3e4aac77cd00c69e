// TruthChannel (record/truth_channel.hpp), driven as the executor drives it: each tick the HAL's
// write() publishes the truth board, then the observer call runs on the same thread. One sample
// per step, the one the step's first tick read (published after the tick before), without
// allocating on the RT side; a full ring drops and counts; the file holds the samples of the
// episode only, as /drift/truth JSON.
#include "record/truth_channel.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "record/mcap_reader.hpp"
#include "tests/support/alloc_guard.hpp"
#include "tests/support/test_config.hpp"

namespace drift::record {
namespace {

constexpr int kTicksPerStep = 4;

// The truth of simulated tick `t`: values that differ per tick.
hal::SceneTruth truthAt(uint64_t t) {
  hal::SceneTruth s;
  s.ticks = t;
  s.sim_time = 0.001 * static_cast<double>(t);
  s.joints = 2;
  s.q[0] = 0.1 * static_cast<double>(t);
  s.q[1] = -0.2 * static_cast<double>(t);
  s.cube_pos = {0.45 + 1e-3 * static_cast<double>(t), 0.15, 0.42};
  s.cube_quat = {1.0, 0.0, 0.0, 0.0};
  s.success = t >= 30 ? 1 : 0;
  s.succeeded = s.success;
  return s;
}

TEST(TruthChannel, OneSamplePerStepFromTheStepsFirstTickWithoutAllocating) {
  hal::TruthBoard board;
  board.writeFromRT(truthAt(0));  // configure()
  TruthChannel ch(board, 64);
  ch.onActivate();
  const std::string path =
      test::binaryDir() + "/truth_channel_test_" + std::to_string(::getpid()) + ".mcap";
  auto w = McapWriter::open(path, McapOptions{});
  ASSERT_TRUE(w.ok()) << w.error();
  ASSERT_TRUE(ch.addChannel(*w).ok());

  uint64_t allocs = 0;
  const bool counting = test::allocCountingAvailable();
  {
    test::AllocGuard g;
    // Ticks 0..3 outside an episode, 4..39 in episode 7, 40..47 in episode 8 (not drained into
    // this file).
    for (uint64_t tick = 0; tick < 48; ++tick) {
      board.writeFromRT(truthAt(tick + 1));  // the HAL's write() of this tick
      const uint64_t ep = tick < 4 ? 0 : tick < 40 ? 7 : 8;
      ch.onTickFromRT(ep, tick, static_cast<int64_t>(tick / kTicksPerStep),
                      1000 + static_cast<int64_t>(tick));
    }
    allocs = g.count();
  }
  if (counting) {
    EXPECT_EQ(allocs, 0U);
  }
  auto n = ch.drain(*w, 7);
  ASSERT_TRUE(n.ok()) << n.error();
  EXPECT_EQ(n.value(), 9U);  // steps 1..9
  EXPECT_EQ(ch.dropped(), 0U);
  ASSERT_TRUE(w->close().ok());

  std::vector<nlohmann::json> msgs;
  auto c = readMcap(path, [&](const McapMessageView& m) {
    if (m.channel->topic == kTopicTruth) {
      msgs.push_back(nlohmann::json::parse(m.data));
      EXPECT_EQ(m.log_time, 1000 + msgs.back()["tick"].get<uint64_t>());
    }
  });
  ASSERT_TRUE(c.ok()) << c.error();
  ASSERT_EQ(msgs.size(), 9U);
  for (size_t i = 0; i < msgs.size(); ++i) {
    const nlohmann::json& m = msgs[i];
    const uint64_t k = i + 1;
    const uint64_t tick = k * kTicksPerStep;
    EXPECT_EQ(m["k"], k);
    EXPECT_EQ(m["tick"], tick);
    // What that tick's read() saw: the truth published by the tick before (tick - 1 + 1).
    const hal::SceneTruth want = truthAt(tick);
    EXPECT_EQ(m["sim_ticks"], want.ticks);
    EXPECT_EQ(m["q"], (std::vector<double>{want.q[0], want.q[1]}));
    EXPECT_EQ(m["cube_pos"][0].get<double>(), want.cube_pos[0]);  // 17 digits: exact
    EXPECT_EQ(m["cube_quat"], (std::vector<double>{1.0, 0.0, 0.0, 0.0}));
    EXPECT_EQ(m["success"], want.success == 1);
  }
  std::filesystem::remove(path);
}

TEST(TruthChannel, EpisodeStartRecordsItsFirstTickAndAFullRingDrops) {
  hal::TruthBoard board;
  board.writeFromRT(truthAt(0));
  TruthChannel ch(board, 4);  // rounded to 4 slots
  ch.onActivate();
  // An episode that starts mid-step (driftctl record start): its first tick is a sample too.
  for (uint64_t tick = 0; tick < 40; ++tick) {
    board.writeFromRT(truthAt(tick + 1));
    ch.onTickFromRT(tick >= 6 ? 3 : 0, tick, static_cast<int64_t>(tick / kTicksPerStep), 0);
  }
  // Samples at ticks 6 (mid-step 1), 8, 12, ... 36: 9 pushed, 4 fit.
  EXPECT_EQ(ch.dropped(), 5U);
  const std::string path =
      test::binaryDir() + "/truth_channel_drop_" + std::to_string(::getpid()) + ".mcap";
  auto w = McapWriter::open(path, McapOptions{});
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE(ch.addChannel(*w).ok());
  auto n = ch.drain(*w, 3);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), 4U);
  ASSERT_TRUE(w->close().ok());
  std::vector<uint64_t> ticks;
  ASSERT_TRUE(readMcap(path, [&](const McapMessageView& m) {
                if (m.channel->topic == kTopicTruth) {
                  ticks.push_back(nlohmann::json::parse(m.data)["tick"].get<uint64_t>());
                }
              }).ok());
  EXPECT_EQ(ticks, (std::vector<uint64_t>{6, 8, 12, 16}));  // the oldest kept, the rest dropped
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace drift::record
