// Stress (label stress, TSan job): writers flat out against readers that check every read is
// one complete write (every pixel/token is a function of its sequence number), and a forked
// writer SIGKILLed mid-write.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <random>
#include <thread>

#include "tests/unit/vision/boards/board_fixture.hpp"

namespace drift::vision {
namespace {

using Clock = std::chrono::steady_clock;
using test::fillPixels;
using test::firstBadPixel;
using test::obsMeta;
using test::tokenPattern;
using test::tokensMatch;

constexpr double kSeconds = 1.0;  // per flat-out test (the whole binary: ~5 s, ~9 s under TSan)

ObservationBoardSpec obsSpec(uint32_t w, uint32_t h) {
  ObservationBoardSpec s;
  s.cameras = {"front", "wrist"};
  s.width = w;
  s.height = h;
  s.joints = 7;
  return s;
}

struct ObsCheck {
  uint64_t ok = 0, busy = 0, bad = 0, last_seq = 0;
  std::string first_error;
};

// One read of camera `cam`, checked against the pattern of the frame_seq it reports.
// The flat pattern (every byte of a frame the same) is a memset: a writer using it runs as fast
// as a reader's copy and laps it often, exercising the retry path.
uint8_t flatByte(uint32_t cam, uint64_t seq) {
  return static_cast<uint8_t>((seq * 13 + cam) & 0xFFU);
}

long firstBadFlat(std::span<const uint8_t> px, uint32_t cam, uint64_t seq) {
  for (size_t j = 0; j < px.size(); ++j) {
    if (px[j] != flatByte(cam, seq)) return static_cast<long>(j);
  }
  return -1;
}

void checkObsRead(const ObservationBoard& b, uint32_t cam, std::vector<uint8_t>& px, ObsCheck& c,
                  bool flat = false) {
  ObservationMeta m;
  const BoardStatus st = b.readLatest(cam, m, px);
  if (st == BoardStatus::kBusy || st == BoardStatus::kEmpty) {
    c.busy += st == BoardStatus::kBusy ? 1 : 0;
    return;
  }
  const ObservationMeta want = obsMeta(cam, m.frame_seq, 7);
  std::string err;
  if (st != BoardStatus::kOk) {
    err = std::string("status ") + toString(st);
  } else if (m.capture_ns != want.capture_ns || m.step != want.step ||
             m.state_ns != want.state_ns || m.joints != 7 || m.q[6] != want.q[6]) {
    err = "meta of frame " + std::to_string(m.frame_seq) + " torn";
  } else if (const long j =
                 flat ? firstBadFlat(px, cam, m.frame_seq) : firstBadPixel(px, cam, m.frame_seq);
             j >= 0) {
    err = "pixel " + std::to_string(j) + " of frame " + std::to_string(m.frame_seq) + " torn";
  } else if (m.frame_seq < c.last_seq) {
    err = "frame_seq went back";
  }
  if (!err.empty()) {
    if (c.bad++ == 0) c.first_error = err;
    return;
  }
  c.last_seq = m.frame_seq;
  ++c.ok;
}

void runObservationStress(uint32_t w, uint32_t h, bool flat) {
  auto board = ObservationBoard::createAnonymous(obsSpec(w, h));
  ASSERT_TRUE(board.ok()) << board.error();
  ObservationBoard& b = board.value();
  std::atomic<bool> stop{false};
  std::vector<std::thread> writers;
  for (uint32_t cam = 0; cam < 2; ++cam) {
    writers.emplace_back([&, cam] {
      uint64_t seq = 1;
      // relaxed: a stop flag, orders nothing.
      while (!stop.load(std::memory_order_relaxed)) {
        const auto px = b.beginWrite(cam);
        if (flat) {
          std::memset(px.data(), flatByte(cam, seq), px.size());
        } else {
          fillPixels(px, cam, seq);
        }
        if (b.commitWrite(cam, obsMeta(cam, seq, 7)) != seq) return;
        ++seq;
      }
    });
  }
  std::vector<ObsCheck> checks(2);
  std::vector<std::thread> readers;
  for (uint32_t r = 0; r < 2; ++r) {
    readers.emplace_back([&, r] {
      std::vector<uint8_t> px(b.pixelBytes());
      // relaxed: a stop flag, orders nothing.
      while (!stop.load(std::memory_order_relaxed))
        checkObsRead(b, r, px, checks[r], flat);
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(kSeconds));
  stop.store(true, std::memory_order_relaxed);  // relaxed: a stop flag
  for (auto& t : writers)
    t.join();
  for (auto& t : readers)
    t.join();
  for (uint32_t r = 0; r < 2; ++r) {
    EXPECT_EQ(checks[r].bad, 0U) << checks[r].first_error;
    EXPECT_GE(checks[r].ok, 3U);  // 224x224 under TSan: ~20 per second
    std::printf("[ stats    ] %ux%u camera %u: %llu ok reads, %llu busy, frames up to %llu\n", w, h,
                r, static_cast<unsigned long long>(checks[r].ok),
                static_cast<unsigned long long>(checks[r].busy),
                static_cast<unsigned long long>(b.latestFrameSeq(r)));
  }
}

TEST(BoardsStress, ObservationWriterFlatOutSmallFrames) {
  runObservationStress(24, 16, false);
}

TEST(BoardsStress, ObservationWriterFlatOut224) {
  runObservationStress(224, 224, false);
}

TEST(BoardsStress, ObservationWriterLapsTheReader224) {
  runObservationStress(224, 224, true);
}

struct FeatCheck {
  uint64_t ok = 0, busy = 0, bad = 0, last_seq = 0;
  std::string first_error;
};

constexpr uint32_t kS = 24;
constexpr uint32_t kD = 40;

// Tokens of seq: S = 1 + seq % kS rows of the pattern, is_image on even rows, all valid.
BoardStatus writeFeatures(FeatureBoard& b, uint64_t seq, std::vector<float>& tok,
                          std::vector<uint8_t>& img, std::vector<uint8_t>& val) {
  const uint32_t s = 1 + static_cast<uint32_t>(seq % kS);
  FeatureMeta m;
  m.feature_seq = seq;
  m.tokens = s;
  m.dim = kD;
  m.n_cameras = 1;
  m.obs_frame_seq[0] = seq * 3;
  m.obs_capture_ns = static_cast<int64_t>(seq) * 7;
  tok = tokenPattern(seq, size_t{s} * kD);
  img.resize(s);
  val.assign(s, 1);
  for (uint32_t i = 0; i < s; ++i)
    img[i] = (i % 2 == 0) ? 1 : 0;
  return b.write(m, tok, img, val);
}

void checkFeatRead(const FeatureBoard& b, std::vector<float>& tok, std::vector<uint8_t>& img,
                   std::vector<uint8_t>& val, FeatCheck& c) {
  FeatureMeta m;
  const BoardStatus st = b.read(m, tok, img, val);
  if (st == BoardStatus::kBusy || st == BoardStatus::kEmpty) {
    c.busy += st == BoardStatus::kBusy ? 1 : 0;
    return;
  }
  std::string err;
  const uint32_t s = 1 + static_cast<uint32_t>(m.feature_seq % kS);
  if (st != BoardStatus::kOk) {
    err = std::string("status ") + toString(st);
  } else if (m.tokens != s || m.obs_frame_seq[0] != m.feature_seq * 3 ||
             m.obs_capture_ns != static_cast<int64_t>(m.feature_seq) * 7) {
    err = "meta of features " + std::to_string(m.feature_seq) + " torn";
  } else if (!tokensMatch(tok.data(), m.feature_seq, size_t{s} * kD)) {
    err = "tokens of features " + std::to_string(m.feature_seq) + " torn";
  } else if (img[0] != 1 || (s > 1 && img[1] != 0) || val[s - 1] != 1) {
    err = "masks torn";
  } else if (m.feature_seq < c.last_seq) {
    err = "feature_seq went back";
  }
  if (!err.empty()) {
    if (c.bad++ == 0) c.first_error = err;
    return;
  }
  c.last_seq = m.feature_seq;
  ++c.ok;
}

TEST(BoardsStress, FeatureWriterFlatOut) {
  auto board = FeatureBoard::createAnonymous({kS, kD});
  ASSERT_TRUE(board.ok()) << board.error();
  FeatureBoard& b = board.value();
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    std::vector<float> tok;
    std::vector<uint8_t> img, val;
    uint64_t seq = 1;
    // relaxed: a stop flag, orders nothing.
    while (!stop.load(std::memory_order_relaxed)) {
      if (writeFeatures(b, seq++, tok, img, val) != BoardStatus::kOk) return;
    }
  });
  std::vector<FeatCheck> checks(2);
  std::vector<std::thread> readers;
  for (uint32_t r = 0; r < 2; ++r) {
    readers.emplace_back([&, r] {
      std::vector<float> tok(kS * kD);
      std::vector<uint8_t> img(kS), val(kS);
      uint64_t seen = 0;
      // relaxed: a stop flag, orders nothing.
      while (!stop.load(std::memory_order_relaxed)) {
        const uint64_t s = b.latestSeq();
        if (s < seen) {
          if (checks[r].bad++ == 0) checks[r].first_error = "latestSeq went back";
        }
        seen = s;
        checkFeatRead(b, tok, img, val, checks[r]);
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(kSeconds));
  stop.store(true, std::memory_order_relaxed);  // relaxed: a stop flag
  writer.join();
  for (auto& t : readers)
    t.join();
  for (auto& c : checks) {
    EXPECT_EQ(c.bad, 0U) << c.first_error;
    EXPECT_GT(c.ok, 10U);
    std::printf("[ stats    ] features: %llu ok reads, %llu busy, seq up to %llu\n",
                static_cast<unsigned long long>(c.ok), static_cast<unsigned long long>(c.busy),
                static_cast<unsigned long long>(b.latestSeq()));
  }
}

// A forked writer (both boards, MAP_SHARED anonymous mappings) is SIGKILLed at random points;
// the parent reads while it writes and after each kill, and a new writer continues.
TEST(BoardsStress, WriterKilledMidWriteNeverYieldsATornFrame) {
  auto obs = ObservationBoard::createAnonymous(obsSpec(64, 48));
  ASSERT_TRUE(obs.ok()) << obs.error();
  auto feat = FeatureBoard::createAnonymous({kS, kD});
  ASSERT_TRUE(feat.ok()) << feat.error();
  std::mt19937 rng(42);
  std::vector<uint8_t> px(obs->pixelBytes());
  std::vector<float> tok(kS * kD);
  std::vector<uint8_t> img(kS), val(kS);
  ObsCheck oc;
  FeatCheck fc;
  uint64_t last_frame = 0, last_feat = 0;
  for (int round = 0; round < 12; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      std::vector<float> t;
      std::vector<uint8_t> i, v;
      // Sequence numbers continue from the boards (a restarted writer never repeats one).
      uint64_t fseq = feat->latestSeq() + 1;
      for (;;) {
        const uint64_t seq = obs->latestFrameSeq(0) + 1;
        fillPixels(obs->beginWrite(0), 0, seq);
        obs->commitWrite(0, obsMeta(0, seq, 7));
        writeFeatures(*feat, fseq++, t, i, v);
      }
    }
    // Let the child get going (the machine may be busy), then kill it at a random point.
    const auto started = Clock::now() + std::chrono::seconds(10);
    while ((obs->latestFrameSeq(0) <= last_frame || feat->latestSeq() <= last_feat) &&
           Clock::now() < started) {
      checkObsRead(*obs, 0, px, oc);
    }
    const auto until = Clock::now() + std::chrono::microseconds(1000 + rng() % 20000);
    while (Clock::now() < until) {
      checkObsRead(*obs, 0, px, oc);
      checkFeatRead(*feat, tok, img, val, fc);
    }
    ::kill(child, SIGKILL);
    ASSERT_EQ(::waitpid(child, nullptr, 0), child);
    for (int k = 0; k < 50; ++k) {
      checkObsRead(*obs, 0, px, oc);
      checkFeatRead(*feat, tok, img, val, fc);
    }
    EXPECT_GT(obs->latestFrameSeq(0), last_frame);
    EXPECT_GT(feat->latestSeq(), last_feat);
    last_frame = obs->latestFrameSeq(0);
    last_feat = feat->latestSeq();
  }
  EXPECT_EQ(oc.bad, 0U) << oc.first_error;
  EXPECT_EQ(fc.bad, 0U) << fc.first_error;
  EXPECT_GT(oc.ok, 100U);
  EXPECT_GT(fc.ok, 100U);
  // After a kill nothing stays stuck: the final reads were of the last complete write.
  ObservationMeta m;
  ASSERT_EQ(obs->readLatest(0, m, px), BoardStatus::kOk);
  EXPECT_EQ(m.frame_seq, last_frame);
  FeatureMeta fm;
  ASSERT_EQ(feat->read(fm, tok, img, val), BoardStatus::kOk);
  EXPECT_EQ(fm.feature_seq, last_feat);
  std::printf("[ stats    ] 12 kills: %llu frame reads, %llu feature reads, %llu + %llu busy\n",
              static_cast<unsigned long long>(oc.ok), static_cast<unsigned long long>(fc.ok),
              static_cast<unsigned long long>(oc.busy), static_cast<unsigned long long>(fc.busy));
}

}  // namespace
}  // namespace drift::vision
