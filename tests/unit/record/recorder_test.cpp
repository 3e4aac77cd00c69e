// The recorder on the real executor, tick by tick: the RT hooks allocate nothing, the file
// holds every tick and chunk, and the replay of it reproduces every command bit for bit.
#include "record/recorder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hal/sim/sim_robot.hpp"
#include "record/mcap_reader.hpp"
#include "record/replay.hpp"
#include "rt/executor.hpp"
#include "tests/support/alloc_guard.hpp"
#include "tests/support/test_config.hpp"

namespace drift::record {
namespace {

namespace fs = std::filesystem;

class RecorderTest : public ::testing::Test {
 protected:
  void SetUp() override { build(""); }
  void build(const std::string& extra) {
    dir_ = fs::temp_directory_path() / ("drift-recorder-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const std::string shm = test::uniqueShmName("rec");
    std::string yaml = test::smallConfigYaml("  interpolation: cubic\n");
    yaml.replace(yaml.find("/drift-test"), 11, shm);
    yaml.replace(yaml.find("  interpolation: linear\n"), 24, "");
    yaml.replace(yaml.find("underrun: hold"), 14, "underrun: " + underrun_);
    yaml += "recording: {enabled: true, dir: " + (dir_ / "rec").string() +
            (extra.empty() ? ", ring_ticks: 4096" : extra) + "}\n";
    const std::string path = (dir_ / "c.yaml").string();
    std::ofstream(path) << yaml;
    auto c = config::loadConfig(path);
    ASSERT_TRUE(c.ok()) << c.error();
    cfg_ = c.value();
    auto s = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg_));
    ASSERT_TRUE(s.ok());
    seg_.emplace(std::move(s.value()));
    sim_ = std::make_unique<hal::SimRobot>(cfg_.robot, cfg_.hal.sim, cfg_.rates.motorHz());
    ASSERT_TRUE(sim_->configure().ok());
    ASSERT_TRUE(sim_->activate().ok());
    auto r = Recorder::create(cfg_, *seg_);
    ASSERT_TRUE(r.ok()) << r.error();
    rec_ = std::move(r.value());
    exec_ = std::make_unique<rt::Executor>(cfg_, *sim_, *seg_);
    exec_->attachObserver(rec_.get());
    ASSERT_TRUE(exec_->activate().ok());
    auto w = rt::ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok());
    writer_.emplace(std::move(w.value()));
  }
  void TearDown() override { reset(); }
  void reset() {
    writer_.reset();
    exec_.reset();
    rec_.reset();
    seg_.reset();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      exec_->tickFromRT(tick_, 0, 0);
      exec_->noteTimingFromRT(0);
      ++tick_;
    }
  }
  int64_t step() const { return static_cast<int64_t>(tick_ / cfg_.rates.ticks_per_step); }
  rt::PublishResult publishRamp(int64_t start, double base, uint32_t prefix = 0) {
    std::vector<float> v(16 * 3);
    for (uint32_t i = 0; i < 16; ++i)
      for (uint32_t j = 0; j < 3; ++j)
        v[i * 3 + j] = static_cast<float>(base + 0.01 * i + 0.001 * j);
    rt::ChunkMeta m;
    m.start_step = start;
    m.obs_step = start - 1;
    m.prefix_len = prefix;
    return writer_->publish(m, v, 16, {});
  }

  fs::path dir_;
  config::Config cfg_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<hal::SimRobot> sim_;
  std::unique_ptr<Recorder> rec_;
  std::unique_ptr<rt::Executor> exec_;
  std::optional<rt::ChunkWriter> writer_;
  uint64_t tick_ = 0;
  std::string underrun_ = "hold";
};

TEST_F(RecorderTest, RecordsEveryTickWithoutAllocatingAndReplaysBitIdentical) {
  auto started = rec_->start("test");
  ASSERT_TRUE(started.ok()) << started.error();
  EXPECT_FALSE(rec_->start("again").ok());  // one episode at a time
  uint64_t allocs = 0;
  const bool counting = test::allocCountingAvailable();
  for (int round = 0; round < 12; ++round) {
    ASSERT_TRUE(publishRamp(step() + 1, 0.02 * round, round == 0 ? 0 : 2).ok());
    test::AllocGuard g;  // the calling (RT) thread's allocations only; the writer thread allocates
    ticks(40);
    if (round == 6) exec_->requestEstop();
    if (round == 7) exec_->requestReset();
    allocs += g.count();
  }
  if (counting) {
    EXPECT_EQ(allocs, 0U);
  }
  auto stopped = rec_->stop("test");
  ASSERT_TRUE(stopped.ok()) << stopped.error();
  EXPECT_EQ(stopped.value(), started.value());
  const RecorderStatus st = rec_->status();
  EXPECT_EQ(st.ticks, tick_);
  EXPECT_EQ(st.dropped_ticks, 0U);
  EXPECT_EQ(st.episodes_finished, 1U);
  EXPECT_EQ(st.refused, 1U);

  uint64_t ticks = 0, chunks = 0, estops = 0;
  auto c = readMcap(stopped.value(), [&](const McapMessageView& m) {
    if (m.channel->topic == "/drift/tick") {
      const auto j = nlohmann::json::parse(m.data);
      EXPECT_EQ(j.at("tick").get<uint64_t>(), ticks);  // every tick, in order
      estops += j.at("took_estop").get<bool>() ? 1 : 0;
      ++ticks;
    }
    if (m.channel->topic == "/drift/chunk") {
      EXPECT_TRUE(nlohmann::json::parse(m.data).at("captured").get<bool>());
      ++chunks;
    }
  });
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(ticks, tick_);
  // The executor inspects no chunk while in fault: the one published in round 7 (after the
  // e-stop, before the reset) is replaced before it is ever seen, so 11 of 12 are recorded.
  EXPECT_EQ(chunks, 11U);
  EXPECT_EQ(estops, 1U);

  ReplayOptions o;
  o.file = stopped.value();
  auto r = runReplay(o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r->from_activation);
  EXPECT_EQ(r->ticks, tick_);
  EXPECT_EQ(r->differing_ticks, 0U);
  EXPECT_EQ(r->chunks_published, 11U);
  EXPECT_EQ(r->faults, 1U);  // the e-stop, re-issued on its tick

  // Another interpolation changes the commands: the replay says by how much.
  std::string other = (dir_ / "linear.yaml").string();
  {
    std::ifstream in(cfg_.file);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string y = ss.str();
    y.replace(y.find("interpolation: cubic"), 20, "interpolation: hold");
    std::ofstream(other) << y;
  }
  o.config_path = other;
  auto d = runReplay(o);
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_GT(d->differing_ticks, 0U);
  EXPECT_GT(d->max_abs_position_diff[0], 0.0);
}

// An episode that would pass recording.max_dir_bytes is refused and counted.
TEST_F(RecorderTest, DirectoryBudgetRefusesAnEpisode) {
  const fs::path big = fs::path(cfg_.recording.dir) / "old.mcap";
  {
    std::ofstream f(big, std::ios::binary);
    f.seekp(static_cast<std::streamoff>(cfg_.recording.max_dir_bytes -
                                        cfg_.recording.max_file_bytes + 1));
    f.put('x');
  }
  auto r = rec_->start("test");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("max_dir_bytes"), std::string::npos) << r.error();
  EXPECT_EQ(rec_->status().refused, 1U);
  EXPECT_EQ(rec_->status().episode, 0U);
  ticks(5);  // nothing recorded, nothing breaks
  fs::remove(big);
  EXPECT_TRUE(rec_->start("test").ok());
}

// A file that reaches recording.max_file_bytes ends the episode (truncated, counted) and is a
// complete MCAP file.
TEST_F(RecorderTest, MaxFileBytesTruncatesAndTheFileStaysValid) {
  reset();
  build(", max_file_bytes: 1048576, chunk_bytes: 4096");
  auto started = rec_->start("test");
  ASSERT_TRUE(started.ok()) << started.error();
  // Until the writer thread has ended the episode (bounded by ticks, not by time): 1 MiB is a
  // few thousand ticks of 3 joints.
  for (int i = 0; i < 5000 && rec_->status().episode != 0; ++i) {
    ASSERT_TRUE(publishRamp(step() + 1, 0.001 * i).ok());
    ticks(100);
    ::usleep(1000);
  }
  const RecorderStatus st = rec_->status();
  ASSERT_EQ(st.episode, 0U);
  EXPECT_EQ(st.truncated, 1U);
  EXPECT_EQ(st.episodes_finished, 1U);
  // Within the bound, give or take what one chunk's compression leaves uncertain.
  EXPECT_LE(st.file_bytes, cfg_.recording.max_file_bytes + cfg_.recording.chunk_bytes);
  EXPECT_GT(st.file_bytes, cfg_.recording.max_file_bytes / 2);
  uint64_t n = 0;
  auto c = readMcap(started.value(), [&](const McapMessageView& m) {
    n += m.channel->topic == "/drift/tick" ? 1 : 0;
  });
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(n, st.ticks);
  EXPECT_LT(n, tick_);  // the later ticks were not recorded
}

// A ring too small for the writer's pace drops records: every tick is either written or
// counted as dropped, and a replay of a file with gaps says so.
TEST_F(RecorderTest, DroppedTicksAreCountedAndTheReplaySeesTheGaps) {
  reset();
  build(", ring_ticks: 64");
  auto started = rec_->start("test");
  ASSERT_TRUE(started.ok()) << started.error();
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(publishRamp(step() + 1, 0.001 * i).ok());
    ticks(100);
  }
  ASSERT_TRUE(rec_->stop("test").ok());
  const RecorderStatus st = rec_->status();
  EXPECT_EQ(st.ticks + st.dropped_ticks, tick_);
  ReplayOptions o;
  o.file = started.value();
  auto r = runReplay(o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->ticks, st.ticks);
  if (r->tick_gaps > 0) {
    EXPECT_GT(st.dropped_ticks, 0U);
  }
  if (st.dropped_ticks == 0) {
    EXPECT_TRUE(r->bitIdentical());
  }
}

// Episodes started mid-run by start() at many points of a run — a chunk pending adoption, while
// tracking, in the fault's deceleration after an e-stop, right after the reset, in an underrun's
// deceleration — carry the executor's snapshot, and each replays bit-identical from it.
TEST_F(RecorderTest, MidRunEpisodesReplayBitIdenticalFromTheirSnapshot) {
  for (const uint64_t start : {25U, 57U, 131U, 245U, 301U, 333U, 455U, 521U, 597U}) {
    SCOPED_TRACE("episode started after tick " + std::to_string(start));
    reset();
    underrun_ = "decelerate";
    tick_ = 0;
    build("");
    std::string path;
    const uint64_t end = 640;
    for (uint64_t t = 0; t < end; ++t) {
      const uint64_t round = t / 40;
      // Chunks two steps ahead (each waits as a candidate), none in rounds 9-12 (the chunk of
      // round 8 runs out: an underrun), an e-stop after round 6 and the reset after round 7.
      if (t % 40 == 0 && round != 6 && (round < 9 || round > 12)) {
        ASSERT_TRUE(
            publishRamp(step() + 2, 0.02 * static_cast<double>(round % 7), round == 0 ? 0 : 2)
                .ok());
      }
      if (t == start) {
        auto r = rec_->start("mid-run");
        ASSERT_TRUE(r.ok()) << r.error();
        path = r.value();
      }
      ticks(1);
      if (t == 6 * 40 + 1) exec_->requestEstop();
      if (t == 8 * 40 - 1) exec_->requestReset();
    }
    ASSERT_TRUE(rec_->stop("test").ok());
    const RecorderStatus st = rec_->status();
    ASSERT_EQ(st.dropped_ticks, 0U);
    EXPECT_EQ(st.snapshots, 1U);
    ReplayOptions o;
    o.file = path;
    auto r = runReplay(o);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_FALSE(r->from_activation);
    EXPECT_TRUE(r->restored_snapshot) << r->snapshot_error;
    EXPECT_EQ(r->snapshot_tick, static_cast<int64_t>(start));
    EXPECT_EQ(r->ticks, end - start - 1);  // from the tick after the snapshot's
    EXPECT_EQ(r->differing_ticks, 0U) << "first at tick " << r->first_difference_tick;
    EXPECT_EQ(r->chunks_not_replayable, 0U);
    EXPECT_EQ(r->tick_gaps, 0U);
  }
}

}  // namespace
}  // namespace drift::record
