// driftd and drift-vision with cameras, both as real processes (docs/vision.md):
//   - a real MJPG/AVI video written here with cv::VideoWriter is drift-vision's camera; its
//     built-in encoder turns the frames into features and driftd's trained DrifOv head into
//     chunks; every chunk's observation is a frame of that video, paired with the robot state
//     of its time (read from driftd's StateBoard);
//   - camera faults: the file vanishes mid-run and comes back (reopen, counters, no request
//     on stale frames) and ends (reopened);
//   - this test as the backbone process over the shm feature board: malformed contents and
//     features of an old observation are refused, good features drive the head;
//   - drift-vision killed with SIGKILL while driftd runs: no request on stale frames, the
//     robot finishes the committed chunk and holds, no fault; a new drift-vision is adopted.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "policy/head/strict_json.hpp"
#include "rt/shm_segment.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"
#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift {
namespace {

using policy::Json;
using vision::BoardStatus;

constexpr int kFrames = 50;
constexpr int kBits = 8;

std::string driftd() {
  return test::binaryDir() + "/daemon/driftd";
}
std::string driftVision() {
  return test::binaryDir() + "/vision/drift-vision";
}
// drift-vision on the same config and segment as driftd; it waits for driftd's boards.
std::vector<std::string> visionArgs(const std::string& cfg, const std::string& shm,
                                    const std::string& report) {
  return {driftVision(), "--config", cfg, "--shm-name", shm, "--report-json", report};
}
std::string tmp(const std::string& name) {
  return "/tmp/drift-vis-" + std::to_string(getpid()) + "-" + name;
}

// Frame i: a gradient, and the index as kBits black/white bars across the top half.
cv::Mat codedFrame(int i, int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool top = y < h / 2;
      const int bit = x * kBits / w;
      const uint8_t v =
          top ? (((i >> bit) & 1) ? 235 : 20) : static_cast<uint8_t>((x + y + 5 * i) % 256);
      m.at<cv::Vec3b>(y, x) = {v, static_cast<uint8_t>(top ? v : 128), v};
    }
  }
  return m;
}

// Decodes the index from an RGB HWC frame of the observation board (stretched, any size).
int decodeIndex(const std::vector<uint8_t>& rgb, int w, int h) {
  int idx = 0;
  for (int b = 0; b < kBits; ++b) {
    const int x = (2 * b + 1) * w / (2 * kBits);
    const int y = h / 4;
    if (rgb[(static_cast<size_t>(y) * w + x) * 3] > 128) idx |= 1 << b;
  }
  return idx;
}

void writeVideo(const std::string& path, int frames) {
  cv::VideoWriter vw(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(320, 240));
  ASSERT_TRUE(vw.isOpened()) << "OpenCV cannot write MJPG/AVI to " << path;
  for (int i = 0; i < frames; ++i)
    vw.write(codedFrame(i, 320, 240));
}

// config/sim.yaml's robot, rates and executor, with `tail` (cameras + policy) appended.
std::string simWith(const std::string& tail) {
  std::string y = test::readFile(test::sourceDir() + "/config/sim.yaml");
  return y.substr(0, y.find("\npolicy:") + 1) + tail;
}

std::string headPolicy(const std::string& features) {
  const std::string m = test::sourceDir() + "/models/sim-demo/";
  return "policy:\n  source: builtin\n  features:\n" + features +
         "  builtin:\n    planner: head\n    model: {weights: " + m +
         "head.safetensors, stats: " + m +
         "stats.json}\n    trigger: {mode: period, period_steps: 5}\n"
         "    delay: {method: max, window: 16, initial_steps: 6}\n";
}

std::string fileCamera(const std::string& path, bool loop) {
  return "cameras:\n  - name: front\n    source: {type: file, path: " + path +
         ", loop: " + (loop ? "true" : "false") +
         "}\n    preprocess: {width: 224, height: 224, resize: stretch}\n"
         "    reopen: {initial_backoff_s: 0.05, max_backoff_s: 0.2}\n"
         "    max_staleness_s: 1.0\n";
}

Json report(const std::string& path) {
  auto j = policy::parseStrictJson(test::readFile(path), path);
  EXPECT_TRUE(j.ok()) << j.error();
  return j.ok() ? j.value() : Json{};
}
const Json& at(const Json& v, std::initializer_list<const char*> keys) {
  static const Json kNull;
  const Json* p = &v;
  for (const char* k : keys) {
    p = policy::findMember(*p, k);
    if (p == nullptr) return kNull;
  }
  return *p;
}
double num(const Json& v, std::initializer_list<const char*> keys) {
  const Json& x = at(v, keys);
  return x.is_number() ? x.get<double>() : std::nan("");
}

void writeFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(DriftdVision, RealVideoThroughBuiltinEncoderAndHeadGivesChunksOfPairedFrames) {
  const std::string video = tmp("coded.avi");
  writeVideo(video, kFrames);
  const std::string shm = test::uniqueShmName("vid");
  const std::string cfg = tmp("video.yaml");
  writeFile(cfg, simWith(fileCamera(video, true) +
                         headPolicy("    source: builtin\n    instruction: reach the goal\n"
                                    "    max_observation_age_s: 1.5\n    builtin: {weights: " +
                                    test::sourceDir() +
                                    "/models/vision-demo/encoder.safetensors, rate_hz: 10}\n")));
  const std::string rep = tmp("video.json");
  test::Child d({driftd(), "--config", cfg, "--duration", "5", "--report-json", rep, "--shm-name",
                 shm, "--no-status"},
                tmp("video.log"));
  ASSERT_GT(d.pid(), 0);
  const std::string vrep = tmp("video-vision.json");
  test::Child vis(visionArgs(cfg, shm, vrep), tmp("video-vision.log"));
  ASSERT_GT(vis.pid(), 0);

  // While it runs: the observation board holds frames of the video, in order, each with the
  // robot state of its capture time.
  std::optional<vision::ObservationBoard> obs;
  for (int i = 0; i < 1000 && !obs; ++i) {
    auto o = vision::ObservationBoard::open(shm + ".obs");
    if (o)
      obs.emplace(std::move(o.value()));
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(obs) << d.output();
  ASSERT_EQ(obs->width(), 224U);
  std::vector<uint8_t> px(obs->pixelBytes());
  int checked = 0;
  uint64_t last_seq = 0;
  for (int i = 0; i < 400 && checked < 20; ++i) {
    vision::ObservationMeta m;
    if (obs->readLatest(0, m, px) == BoardStatus::kOk && m.frame_seq != last_seq) {
      last_seq = m.frame_seq;
      // Every frame of the file is delivered once per pass: frame_seq 1 is frame 0.
      EXPECT_EQ(decodeIndex(px, 224, 224), static_cast<int>((m.frame_seq - 1) % kFrames))
          << "frame_seq " << m.frame_seq;
      EXPECT_GE(m.step, 0);
      EXPECT_EQ(m.joints, 6U);
      EXPECT_LT(std::llabs(m.capture_ns - m.state_ns), 250'000'000LL)
          << "state paired with a frame must be of its time";
      ++checked;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
  }
  EXPECT_GE(checked, 10);
  ASSERT_EQ(d.wait(90), 0) << d.output();
  vis.signal(SIGTERM);
  ASSERT_EQ(vis.wait(30), 0) << vis.output();

  const Json r = report(rep);
  const Json& w = at(r, {"driftd", "worker"});
  EXPECT_EQ(at(w, {"planner"}).get<std::string>(), "drifov-head");
  EXPECT_GE(num(w, {"published"}), 3);
  EXPECT_GE(num(w, {"features", "used"}), 3);
  EXPECT_EQ(num(w, {"plan_errors"}), 0);
  EXPECT_EQ(at(r, {"driftd", "vision", "source"}).get<std::string>(), "builtin");
  const Json rv = report(vrep);
  EXPECT_EQ(num(rv, {"drift_vision", "connections"}), 1);
  const Json& v = at(rv, {"drift_vision", "vision"});
  EXPECT_EQ(at(v, {"source"}).get<std::string>(), "builtin");
  EXPECT_GE(num(v, {"encoder", "encodings"}), 3);
  EXPECT_EQ(num(v, {"encoder", "errors"}), 0);
  ASSERT_TRUE(at(v, {"cameras"}).is_array());
  EXPECT_GE(num(at(v, {"cameras"}).at(0), {"frames"}), 25);
  EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);

  // Every published chunk came from a captured frame whose paired state is of its time, was
  // requested after that frame (within max_observation_age_s) and is aligned after it.
  const Json& chunks = at(w, {"recent_chunks"});
  ASSERT_TRUE(chunks.is_array());
  ASSERT_GE(chunks.size(), 3U);
  double prev_fseq = 0;
  for (const Json& c : chunks) {
    const double cap = num(c, {"obs_capture_ns"}), st = num(c, {"obs_state_ns"});
    EXPECT_GE(num(c, {"frame_seq0"}), 1);
    EXPECT_LT(std::abs(cap - st), 250e6);
    EXPECT_GE(num(c, {"request_ns"}), cap);
    EXPECT_LE(num(c, {"request_ns"}) - cap, 1.5e9);
    EXPECT_GE(num(c, {"publish_ns"}), num(c, {"request_ns"}));
    EXPECT_GE(num(c, {"obs_step"}), 0);
    EXPECT_LE(num(c, {"obs_step"}), num(c, {"k0"}));
    EXPECT_GE(num(c, {"feature_seq"}), prev_fseq);
    prev_fseq = num(c, {"feature_seq"});
  }
  std::filesystem::remove(video);
}

TEST(DriftdVision, CameraFileVanishesAndReturnsAndEnds) {
  const std::string video = tmp("gone.avi");
  const std::string away = video + ".away";
  writeVideo(video, 20);  // 0.8 s at 25 fps: ends (and is reopened) several times
  const std::string shm = test::uniqueShmName("gone");
  const std::string cfg = tmp("gone.yaml");
  writeFile(cfg, simWith(fileCamera(video, false) +
                         headPolicy("    source: builtin\n    max_observation_age_s: 1.5\n"
                                    "    builtin: {weights: " +
                                    test::sourceDir() +
                                    "/models/vision-demo/encoder.safetensors, rate_hz: 10}\n")));
  const std::string rep = tmp("gone.json");
  test::Child d({driftd(), "--config", cfg, "--duration", "7", "--report-json", rep, "--shm-name",
                 shm, "--no-status"},
                tmp("gone.log"));
  ASSERT_GT(d.pid(), 0);
  const std::string vrep = tmp("gone-vision.json");
  test::Child vis(visionArgs(cfg, shm, vrep), tmp("gone-vision.log"));
  ASSERT_GT(vis.pid(), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  std::filesystem::rename(video, away);  // the "device" vanishes
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  std::filesystem::rename(away, video);  // and comes back
  ASSERT_EQ(d.wait(90), 0) << d.output();
  vis.signal(SIGTERM);
  ASSERT_EQ(vis.wait(30), 0) << vis.output();

  const Json r = report(rep);
  const Json rv = report(vrep);
  ASSERT_TRUE(at(rv, {"drift_vision", "vision", "cameras"}).is_array()) << vis.output();
  const Json& cam = at(rv, {"drift_vision", "vision", "cameras"}).at(0);
  EXPECT_GE(num(cam, {"file_ends"}), 1);
  EXPECT_GE(num(cam, {"open_failures"}), 1) << "the vanished file is retried";
  EXPECT_GE(num(cam, {"reopens"}), 2) << "after each end and after it came back";
  const Json& w = at(r, {"driftd", "worker"});
  EXPECT_GE(num(w, {"features", "skipped_stale_frames"}), 1)
      << "while the camera was gone, no request started";
  EXPECT_GE(num(w, {"published"}), 2);
  EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);
  // No chunk was computed from a frame older than max_observation_age_s at request time.
  for (const Json& c : at(w, {"recent_chunks"}))
    EXPECT_LE(num(c, {"request_ns"}) - num(c, {"obs_capture_ns"}), 1.5e9);
  std::filesystem::remove(video);
}

// This test plays the backbone over the shm boards (what tools/drift_vision.py does).
TEST(DriftdVision, ExternalBackboneMalformedAndOldFeaturesAreRefused) {
  const std::string shm = test::uniqueShmName("ext");
  const std::string cfg = tmp("ext.yaml");
  writeFile(cfg,
            simWith("cameras:\n  - {name: front, source: {type: pattern}, width: 160, height: "
                    "120, fps: 30, preprocess: {width: 32, height: 32}, max_staleness_s: 1.0}\n" +
                    headPolicy("    source: shm\n    max_tokens: 16\n"
                               "    max_observation_age_s: 1.0\n")));
  const std::string rep = tmp("ext.json");
  test::Child d({driftd(), "--config", cfg, "--duration", "6", "--report-json", rep, "--shm-name",
                 shm, "--no-status"},
                tmp("ext.log"));
  ASSERT_GT(d.pid(), 0);
  test::Child vis(visionArgs(cfg, shm, tmp("ext-vision.json")), tmp("ext-vision.log"));
  ASSERT_GT(vis.pid(), 0);
  std::optional<vision::ObservationBoard> obs;
  std::optional<vision::FeatureBoard> feat;
  for (int i = 0; i < 1000 && !(obs && feat); ++i) {
    if (!obs) {
      auto o = vision::ObservationBoard::open(shm + ".obs");
      if (o) obs.emplace(std::move(o.value()));
    }
    if (!feat) {
      auto f = vision::FeatureBoard::open(shm + ".feat", vision::BoardAccess::kWrite);
      if (f) feat.emplace(std::move(f.value()));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(obs && feat) << d.output();
  const uint32_t dim = feat->dim();
  ASSERT_EQ(dim, 64U);  // the trained head's vl_dim
  auto latest = [&] {
    vision::ObservationMeta m;
    for (int i = 0; i < 500 && obs->readLatest(0, m, {}) != BoardStatus::kOk; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return m;
  };
  std::vector<float> tok(6 * dim, 0.1f);
  const std::vector<uint8_t> img{1, 1, 1, 1, 0, 0}, valid(6, 1);
  auto write = [&](int64_t shift_ns) {
    std::array<vision::ObservationMeta, 1> f{latest()};
    vision::FeatureMeta m = vision::featureMetaFrom(f);
    m.obs_capture_ns += shift_ns;
    m.tokens = 6;
    m.dim = dim;
    return feat->write(m, tok, img, valid);
  };
  // 1. Malformed contents behind the API (a broken backbone): a token count beyond S_max.
  ASSERT_EQ(write(0), BoardStatus::kOk);
  auto* h = reinterpret_cast<vision::FeatHeader*>(feat->rawBase());
  for (uint64_t b = 0; b < 2; ++b) {
    auto* bh = reinterpret_cast<vision::FeatBufferHeader*>(feat->rawBase() + h->buffers_offset +
                                                           b * h->buffer_stride);
    bh->tokens.store(1'000'000, std::memory_order_release);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  // 2. Features of an observation 3 s old.
  ASSERT_EQ(write(-3'000'000'000LL), BoardStatus::kOk);
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  // 3. Good features, refreshed at 5 Hz.
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(write(0), BoardStatus::kOk);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(d.wait(90), 0) << d.output();
  vis.signal(SIGTERM);
  ASSERT_EQ(vis.wait(30), 0) << vis.output();
  const Json r = report(rep);
  const Json& w = at(r, {"driftd", "worker"});
  EXPECT_GE(num(w, {"features", "skipped_rejected"}), 1);
  EXPECT_GE(num(w, {"features", "skipped_stale_features"}), 1);
  EXPECT_GE(num(at(r, {"driftd", "vision"}), {"board_corrupt"}), 1);
  EXPECT_GE(num(w, {"published"}), 3);
  EXPECT_EQ(num(w, {"plan_errors"}), 0);
  // Every chunk came from the good features (sequence 3 onwards: 1 was corrupted, 2 was old).
  for (const Json& c : at(w, {"recent_chunks"}))
    EXPECT_GE(num(c, {"feature_seq"}), 3);
  EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);
}

// A backbone on "another host": drift-ddsbackbone as its own process over Cyclone DDS on
// loopback. drift-vision publishes the camera's frames with their paired state; the features
// that come back echo the observation's identity and robot-clock stamps, are written to the
// feature board and drive driftd's head.
TEST(DriftdVision, RemoteBackboneOverDds) {
  const std::string shm = test::uniqueShmName("dds");
  const std::string prefix = "rt/drift/test" + std::to_string(getpid());
  const std::string cfg = tmp("dds.yaml");
  writeFile(cfg,
            simWith("cameras:\n  - {name: front, source: {type: pattern}, width: 160, height: "
                    "120, fps: 30, preprocess: {width: 32, height: 32}, max_staleness_s: 1.0}\n" +
                    headPolicy("    source: dds\n    max_tokens: 16\n"
                               "    max_observation_age_s: 1.0\n"
                               "    dds: {domain: 207, topic_prefix: " +
                               prefix + ", cyclonedds_config: " + DRIFT_DDS_LOOPBACK_XML + "}\n")));
  const std::string rep = tmp("dds.json");
  test::Child d({driftd(), "--config", cfg, "--duration", "6", "--report-json", rep, "--shm-name",
                 shm, "--no-status"},
                tmp("dds.log"));
  ASSERT_GT(d.pid(), 0);
  const std::string vrep = tmp("dds-vision.json");
  test::Child vis(visionArgs(cfg, shm, vrep), tmp("dds-vision.log"));
  ASSERT_GT(vis.pid(), 0);
  test::Child bb(
      {DRIFT_DDS_BACKBONE, "--domain", "207", "--cyclonedds-config", DRIFT_DDS_LOOPBACK_XML,
       "--prefix", prefix, "--dim", "64", "--tokens", "10", "--cameras", "1", "--duration", "8"},
      tmp("dds-backbone.log"));
  ASSERT_GT(bb.pid(), 0);
  ASSERT_EQ(d.wait(90), 0) << d.output();
  vis.signal(SIGTERM);
  ASSERT_EQ(vis.wait(30), 0) << vis.output();
  bb.signal(SIGTERM);
  bb.wait(20);

  const Json r = report(rep);
  const Json rv = report(vrep);
  const Json& b = at(rv, {"drift_vision", "vision", "dds"});
  EXPECT_GE(num(b, {"frames_published"}), 30) << bb.output();
  EXPECT_GE(num(b, {"features_written"}), 10) << bb.output();
  EXPECT_EQ(num(b, {"board_refused"}), 0);
  const Json& w = at(r, {"driftd", "worker"});
  EXPECT_GE(num(w, {"features", "used"}), 5);
  EXPECT_GE(num(w, {"published"}), 5);
  EXPECT_EQ(num(w, {"plan_errors"}), 0);
  for (const Json& c : at(w, {"recent_chunks"})) {
    EXPECT_GE(num(c, {"frame_seq0"}), 1);
    EXPECT_LT(std::abs(num(c, {"obs_capture_ns"}) - num(c, {"obs_state_ns"})), 250e6);
    EXPECT_LE(num(c, {"request_ns"}) - num(c, {"obs_capture_ns"}), 1.0e9);
    EXPECT_LE(num(c, {"obs_step"}), num(c, {"k0"}));
  }
  EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);
}

}  // namespace
}  // namespace drift

namespace drift {
namespace {

// Adopted chunks, as driftctl reads them: driftd's segment, read-only.
uint64_t adopted(const rt::ShmSegment& seg) {
  return rt::snapshotTelemetry(seg).adopted;
}

// drift-vision dies (SIGKILL: no cleanup) while driftd runs: the camera frames go stale, the
// worker starts no request, the robot runs out the chunk already committed and holds (the
// underrun policy), with no fault and driftd running; a new drift-vision reconnects to the
// same boards and its features drive the head again.
TEST(DriftdVision, KilledVisionProcessStopsRequestsAndARestartedOneIsAdoptedAgain) {
  const std::string shm = test::uniqueShmName("kill");
  const std::string cfg = tmp("kill.yaml");
  writeFile(cfg, simWith("cameras:\n  - {name: front, source: {type: pattern}, width: 160, "
                         "height: 120, fps: 30, preprocess: {width: 224, height: 224, resize: "
                         "stretch}, max_staleness_s: 0.5}\n" +
                         headPolicy("    source: builtin\n    max_observation_age_s: 1.5\n"
                                    "    builtin: {weights: " +
                                    test::sourceDir() +
                                    "/models/vision-demo/encoder.safetensors, rate_hz: 10}\n")));
  const std::string rep = tmp("kill.json");
  // The duration only bounds a broken run; the test ends driftd with SIGTERM.
  test::Child d({driftd(), "--config", cfg, "--duration", "120", "--report-json", rep, "--shm-name",
                 shm, "--no-status"},
                tmp("kill.log"));
  ASSERT_GT(d.pid(), 0);
  auto vis = std::make_unique<test::Child>(visionArgs(cfg, shm, tmp("kill-vision1.json")),
                                           tmp("kill-vision1.log"));
  ASSERT_GT(vis->pid(), 0);
  std::optional<rt::ShmSegment> seg;
  for (int i = 0; i < 1000 && !seg; ++i) {
    auto s = rt::ShmSegment::open(shm, false);
    if (s)
      seg.emplace(std::move(s.value()));
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(seg) << d.output();
  // Bounded waits: a slow machine only makes them take longer.
  auto waitAdopted = [&](uint64_t n) {
    for (int i = 0; i < 3000 && adopted(*seg) < n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return adopted(*seg);
  };
  ASSERT_GE(waitAdopted(3), 3U) << d.output() << vis->output();

  vis->signal(SIGKILL);
  ASSERT_EQ(vis->wait(20), 128 + SIGKILL);
  vis.reset();
  // Frames are stale 0.5 s after the kill, features 1.5 s after their capture: after 3 s no
  // request has started for a while, and the last chunk published before has run out.
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  const uint64_t after_kill = adopted(*seg);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const rt::TelemetrySnapshot held = rt::snapshotTelemetry(*seg);
  EXPECT_EQ(held.adopted, after_kill) << "no chunk without a live vision process";
  EXPECT_EQ(held.lifecycle, rt::Lifecycle::kActive) << "the robot holds, it does not fault";
  EXPECT_EQ(held.faults, 0U);
  EXPECT_GE(held.underruns, 1U) << "the committed chunk ran out (underrun policy: decelerate)";

  const std::string vrep = tmp("kill-vision2.json");
  vis = std::make_unique<test::Child>(visionArgs(cfg, shm, vrep), tmp("kill-vision2.log"));
  ASSERT_GT(vis->pid(), 0);
  EXPECT_GE(waitAdopted(after_kill + 3), after_kill + 3) << vis->output();

  d.signal(SIGTERM);
  ASSERT_EQ(d.wait(90), 0) << d.output();
  vis->signal(SIGTERM);
  ASSERT_EQ(vis->wait(30), 0) << vis->output();
  const Json r = report(rep);
  const Json& w = at(r, {"driftd", "worker"});
  EXPECT_GE(
      num(w, {"features", "skipped_stale_frames"}) + num(w, {"features", "skipped_stale_features"}),
      1)
      << "requests not started while drift-vision was dead are counted";
  EXPECT_EQ(num(w, {"plan_errors"}), 0);
  EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);
  EXPECT_EQ(at(r, {"driftd", "safe_stop"}).get<bool>(), true);
  EXPECT_EQ(num(report(vrep), {"drift_vision", "connections"}), 1);
}

}  // namespace
}  // namespace drift

namespace drift {
namespace {

// driftd ends and a new driftd starts on the same names (a systemd restart): drift-vision,
// still running, notices that the boards' owner is gone, drops its mappings and reconnects
// to the new boards; the new driftd's head runs on its frames.
TEST(DriftdVision, VisionProcessReconnectsToARestartedDriftd) {
  const std::string shm = test::uniqueShmName("restart");
  const std::string cfg = tmp("restart.yaml");
  writeFile(cfg, simWith("cameras:\n  - {name: front, source: {type: pattern}, width: 160, height: "
                         "120, fps: 30, preprocess: {width: 224, height: 224, resize: stretch}, "
                         "max_staleness_s: 0.5}\n" +
                         headPolicy("    source: builtin\n    max_observation_age_s: 1.5\n"
                                    "    builtin: {weights: " +
                                    test::sourceDir() +
                                    "/models/vision-demo/encoder.safetensors, rate_hz: 10}\n")));
  const std::string vrep = tmp("restart-vision.json");
  test::Child vis(visionArgs(cfg, shm, vrep), tmp("restart-vision.log"));
  ASSERT_GT(vis.pid(), 0);
  for (int run = 0; run < 2; ++run) {
    const std::string rep = tmp("restart" + std::to_string(run) + ".json");
    test::Child d({driftd(), "--config", cfg, "--duration", "4", "--report-json", rep, "--shm-name",
                   shm, "--no-status"},
                  tmp("restart" + std::to_string(run) + ".log"));
    ASSERT_GT(d.pid(), 0);
    ASSERT_EQ(d.wait(90), 0) << d.output();
    const Json r = report(rep);
    EXPECT_GE(num(r, {"driftd", "worker", "features", "used"}), 3) << "run " << run << "\n"
                                                                   << vis.output();
    EXPECT_EQ(num(r, {"telemetry", "faults"}), 0);
  }
  vis.signal(SIGTERM);
  ASSERT_EQ(vis.wait(30), 0) << vis.output();
  const Json rv = report(vrep);
  EXPECT_EQ(num(rv, {"drift_vision", "connections"}), 2) << vis.output();
  EXPECT_GE(num(rv, {"drift_vision", "disconnections"}), 1);
  EXPECT_GE(num(at(rv, {"drift_vision", "vision", "encoder"}), {"encodings"}), 3);
}

}  // namespace
}  // namespace drift
