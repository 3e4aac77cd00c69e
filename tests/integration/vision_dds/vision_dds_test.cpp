// Features over DDS (issue 8, `policy.features.source: dds`), real Cyclone DDS participants on
// the loopback-only config:
//   - VisionObservationPublisher → drift-ddsbackbone (a child process) → VisionFeatureSubscriber:
//     the features echo the observation's identity (frame_seq per camera in camera order, the
//     oldest capture_ns, step, state_ns) and equal the documented function of the images;
//   - a 640x480 frame makes the round trip;
//   - malformed FeatureFrames from a raw DDS writer are rejected with their own counter and
//     never delivered; a new writer restarts the sequence;
//   - the tool's --bench mode completes round trips.
// Every test has its own domain id and topic prefix, so parallel tests never see each other.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/clock.hpp"
#include "comms/dds/participant.hpp"
#include "comms/dds/vision_topics.hpp"
#include "drift_vision.h"
#include "tests/support/process.hpp"

namespace drift::comms::dds {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kXml = DRIFT_DDS_LOOPBACK_XML;
const std::string kBackbone = DRIFT_DDS_BACKBONE_BIN;

std::string prefixFor(const std::string& test) {
  return "rt/drift/vision_test/" + test + "_" + std::to_string(::getpid());
}

fs::path tempDir(const std::string& test) {
  const fs::path d =
      fs::temp_directory_path() / ("drift-vision-dds-" + test + "-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::unique_ptr<Participant> participant(uint32_t domain) {
  setenv("CYCLONEDDS_URI", ("file://" + kXml).c_str(), 1);
  auto p = Participant::create(ParticipantConfig{domain, kXml});
  EXPECT_TRUE(p.ok()) << p.error();
  return p.ok() ? std::move(p.value()) : nullptr;
}

std::vector<uint8_t> pattern(uint32_t w, uint32_t h, uint32_t seed) {
  std::vector<uint8_t> img(size_t{w} * h * 3);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x)
      for (uint32_t c = 0; c < 3; ++c)
        img[(size_t{y} * w + x) * 3 + c] = static_cast<uint8_t>(x * 7 + y * 13 + c * 50 + seed);
  return img;
}

// The documented stand-in function (docs/dds.md "Features over DDS"), written again here
// from the documentation, independent of tools/dds_backbone/backbone_features.cpp.
struct Expected {
  std::vector<float> data;
  std::vector<uint8_t> is_image, valid;
};
struct Img {
  uint32_t w, h;
  const std::vector<uint8_t>* rgb;
};
Expected expectedFeatures(const std::vector<Img>& imgs, const std::string& instr, uint32_t T,
                          uint32_t D) {
  Expected e;
  e.data.assign(size_t{T} * D, 0.0f);
  e.is_image.assign(T, 0);
  e.valid.assign(T, 0);
  const uint32_t C = static_cast<uint32_t>(imgs.size());
  const uint32_t n = (T - 1) / C;
  for (uint32_t c = 0; c < C; ++c) {
    for (uint32_t k = 0; k < n; ++k) {
      const uint32_t t = c * n + k;
      const uint32_t r0 = k * imgs[c].h / n, r1 = (k + 1) * imgs[c].h / n;
      double mean[3] = {};
      for (int ch = 0; ch < 3; ++ch) {
        uint64_t sum = 0;
        for (uint32_t y = r0; y < r1; ++y)
          for (uint32_t x = 0; x < imgs[c].w; ++x)
            sum += (*imgs[c].rgb)[(size_t{y} * imgs[c].w + x) * 3 + ch];
        const double cnt = static_cast<double>(r1 - r0) * imgs[c].w;
        mean[ch] = cnt > 0 ? static_cast<double>(sum) / (cnt * 255.0) : 0.0;
      }
      for (uint32_t j = 0; j < D; ++j)
        e.data[size_t{t} * D + j] = static_cast<float>(mean[j % 3] + 0.001 * (j / 3));
      e.is_image[t] = 1;
      e.valid[t] = r1 > r0 ? 1 : 0;
    }
  }
  uint64_t h = 14695981039346656037ULL;
  for (unsigned char ch : instr) {
    h ^= ch;
    h *= 1099511628211ULL;
  }
  for (uint32_t t = C * n; t < T; ++t) {
    for (uint32_t j = 0; j < D; ++j) {
      const uint32_t u = t - C * n;
      e.data[size_t{t} * D + j] =
          static_cast<float>(static_cast<double>((h >> ((j + 7 * u) % 57)) & 0xFF) / 255.0);
    }
    e.valid[t] = instr.empty() ? 0 : 1;
  }
  return e;
}

void expectFeatures(const FeatureIn& f, const Expected& e) {
  ASSERT_EQ(f.data.size(), e.data.size());
  size_t bad = 0;
  for (size_t i = 0; i < e.data.size(); ++i)
    if (std::abs(f.data[i] - e.data[i]) > 1e-6f) ++bad;
  EXPECT_EQ(bad, 0U) << "values differing from the documented function";
  EXPECT_EQ(f.is_image, e.is_image);
  EXPECT_EQ(f.valid, e.valid);
}

bool waitMatched(const VisionObservationPublisher* pub, const VisionFeatureSubscriber* sub,
                 double seconds) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < until) {
    if ((pub == nullptr || pub->matchedReaders() > 0) &&
        (sub == nullptr || sub->matchedWriters() > 0)) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

std::unique_ptr<drift::test::Child> startBackbone(uint32_t domain, const std::string& prefix,
                                                  const fs::path& log,
                                                  std::vector<std::string> extra) {
  std::vector<std::string> argv = {
      kBackbone,  "--domain", std::to_string(domain), "--cyclonedds-config", kXml,
      "--prefix", prefix};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<drift::test::Child>(argv, log.string());
}

TEST(VisionDds, TopicNamesAndQos) {
  const VisionTopicNames n = visionTopicNames("rt/x/");
  EXPECT_EQ(n.observation, "rt/x/observation");
  EXPECT_EQ(n.features, "rt/x/features");
  EXPECT_EQ(visionTopicNames().features, "rt/drift/vision/features");
  EXPECT_EQ(defaultObservationQos().reliability, Reliability::kBestEffort);
  EXPECT_EQ(defaultFeatureQos().reliability, Reliability::kReliable);
  EXPECT_EQ(defaultFeatureQos().depth, 1U);
}

// Two cameras, published in reverse camera order, several observations: each FeatureFrame
// echoes the frames it came from and carries the documented values.
TEST(VisionDds, RoundTripThroughBackboneProcessEchoesObservationIdentity) {
  constexpr uint32_t kDomain = 201, kDim = 24, kTokens = 11;  // 2 cameras x 5 bands + 1 text
  const std::string prefix = prefixFor("roundtrip");
  const fs::path dir = tempDir("roundtrip");
  auto part = participant(kDomain);
  ASSERT_NE(part, nullptr);
  const VisionTopicNames names = visionTopicNames(prefix);
  auto pub = VisionObservationPublisher::create(*part, {names.observation});
  ASSERT_TRUE(pub.ok()) << pub.error();
  VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits = {kDim, 16, "testbot"};
  auto sub = VisionFeatureSubscriber::create(*part, sc);
  ASSERT_TRUE(sub.ok()) << sub.error();
  auto bb = startBackbone(
      kDomain, prefix, dir / "backbone.log",
      {"--dim", std::to_string(kDim), "--tokens", std::to_string(kTokens), "--cameras", "2"});
  ASSERT_TRUE(waitMatched(pub.value().get(), sub.value().get(), 20)) << bb->output();

  const std::vector<double> q = {0.1, -0.2, 0.3};
  const std::string instr = "put the red cube in the bowl";
  uint64_t last_feature_seq = 0;
  for (int64_t step = 100; step < 105; ++step) {
    const auto img0 = pattern(64, 48, static_cast<uint32_t>(step));
    const auto img1 = pattern(32, 40, static_cast<uint32_t>(step * 3));
    const uint64_t seq0 = static_cast<uint64_t>(step) * 2, seq1 = static_cast<uint64_t>(step) + 7;
    const int64_t t = base::monotonicNs();
    const int64_t cap0 = t - 2'000'000, cap1 = t - 3'000'000, state_ns = t - 1'000'000;
    FeatureIn f;
    bool got = false;
    const auto until = Clock::now() + std::chrono::seconds(10);
    while (!got && Clock::now() < until) {
      // Best-effort observations: publish again until the features come back.
      for (uint32_t cam : {1U, 0U}) {
        ObservationIn o;
        o.robot = "testbot";
        o.camera = cam;
        o.camera_name = cam == 0 ? "wrist" : "head";
        o.frame_seq = cam == 0 ? seq0 : seq1;
        o.capture_ns = cam == 0 ? cap0 : cap1;
        o.step = step;
        o.state_ns = state_ns;
        o.q = q;
        o.width = cam == 0 ? 64 : 32;
        o.height = cam == 0 ? 48 : 40;
        o.rgb = cam == 0 ? img0 : img1;
        o.instruction = instr;
        o.instruction_seq = 1;
        ASSERT_TRUE(pub.value()->publish(o).ok());
      }
      const auto wait_until = Clock::now() + std::chrono::milliseconds(300);
      while (!got && Clock::now() < wait_until) {
        if (sub.value()->waitAndPoll(f, DDS_MSECS(50)) && f.obs_step == step) got = true;
      }
    }
    ASSERT_TRUE(got) << "no features for step " << step << "\n" << bb->output();
    EXPECT_GT(f.feature_seq, last_feature_seq);
    last_feature_seq = f.feature_seq;
    ASSERT_EQ(f.obs_frames, 2U);
    EXPECT_EQ(f.obs_frame_seq[0], seq0);  // camera order, not publication order
    EXPECT_EQ(f.obs_frame_seq[1], seq1);
    EXPECT_EQ(f.obs_capture_ns, cap1);  // the oldest capture, robot clock as sent
    EXPECT_EQ(f.obs_state_ns, state_ns);
    EXPECT_EQ(f.tokens, kTokens);
    EXPECT_EQ(f.dim, kDim);
    EXPECT_GE(f.received_ns, t);
    expectFeatures(f, expectedFeatures({{64, 48, &img0}, {32, 40, &img1}}, instr, kTokens, kDim));
  }
  const VisionFeatureCounters c = sub.value()->counters();
  EXPECT_EQ(c.rejectedTotal(), 0U);
  EXPECT_GE(c.delivered, 5U);
  bb->signal(SIGTERM);
  EXPECT_EQ(bb->wait(10), 0) << bb->output();
}

// A 640x480 frame (921,600 bytes, hundreds of fragments) through start()'s callback thread.
TEST(VisionDds, LargeFrameRoundTripThroughCallbackThread) {
  constexpr uint32_t kDomain = 202, kDim = 48, kTokens = 17, kW = 640, kH = 480;
  const std::string prefix = prefixFor("large");
  const fs::path dir = tempDir("large");
  auto part = participant(kDomain);
  ASSERT_NE(part, nullptr);
  const VisionTopicNames names = visionTopicNames(prefix);
  auto pub = VisionObservationPublisher::create(*part, {names.observation});
  ASSERT_TRUE(pub.ok()) << pub.error();
  VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits = {kDim, kTokens, ""};
  auto sub = VisionFeatureSubscriber::create(*part, sc);
  ASSERT_TRUE(sub.ok()) << sub.error();
  std::mutex m;
  std::vector<FeatureIn> got;
  ASSERT_TRUE(sub.value()
                  ->start([&](const FeatureIn& f) {
                    std::lock_guard lock(m);
                    got.push_back(f);
                  })
                  .ok());
  EXPECT_FALSE(sub.value()->start([](const FeatureIn&) {}).ok());  // one thread at most
  auto bb = startBackbone(
      kDomain, prefix, dir / "backbone.log",
      {"--dim", std::to_string(kDim), "--tokens", std::to_string(kTokens), "--count", "1"});
  ASSERT_TRUE(waitMatched(pub.value().get(), sub.value().get(), 20)) << bb->output();

  const auto img = pattern(kW, kH, 5);
  ObservationIn o;
  o.robot = "big";
  o.camera = 3;
  o.frame_seq = 42;
  o.capture_ns = base::monotonicNs();
  o.step = 9;
  o.state_ns = o.capture_ns;
  o.width = kW;
  o.height = kH;
  o.rgb = img;  // no instruction: the text token is marked invalid
  bool done = false;
  const auto until = Clock::now() + std::chrono::seconds(20);
  while (!done && Clock::now() < until) {
    ASSERT_TRUE(pub.value()->publish(o).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    std::lock_guard lock(m);
    done = !got.empty();
  }
  sub.value()->stop();
  ASSERT_TRUE(done) << bb->output();
  const FeatureIn& f = got.front();
  EXPECT_EQ(f.obs_frames, 1U);
  EXPECT_EQ(f.obs_frame_seq[0], 42U);
  EXPECT_EQ(f.obs_capture_ns, o.capture_ns);
  EXPECT_EQ(f.obs_step, 9);
  expectFeatures(f, expectedFeatures({{kW, kH, &img}}, "", kTokens, kDim));
  EXPECT_EQ(f.valid.back(), 0);
  EXPECT_EQ(bb->wait(10), 0) << bb->output();  // --count 1: it ends by itself
}

// A raw FeatureFrame writer (what a buggy or hostile backbone could send).
class RawFeatures {
 public:
  RawFeatures(Participant& p, const std::string& topic) {
    auto t = p.topic(&drift_msg_FeatureFrame_desc, topic);
    EXPECT_TRUE(t.ok()) << t.error();
    topic_ = std::move(t.value());
    auto w = p.writer(topic_, defaultFeatureQos());
    EXPECT_TRUE(w.ok()) << w.error();
    writer_ = std::move(w.value());
  }
  // A valid frame for dim D, T tokens; callers then break one thing.
  struct Frame {
    std::string robot = "r1";
    uint64_t seq = 1;
    std::vector<uint64_t> obs = {11};
    int64_t capture_ns = base::monotonicNs() - 1'000'000;
    uint32_t tokens = 4, dim = 8;
    std::vector<float> data = std::vector<float>(32, 0.5f);
    std::vector<uint8_t> is_image = {1, 1, 1, 0}, valid = {1, 1, 1, 1};
  };
  void write(Frame& f) {
    drift_msg_FeatureFrame s{};
    std::snprintf(s.robot, sizeof(s.robot), "%s", f.robot.c_str());
    s.feature_seq = f.seq;
    auto seq = [](auto& dst, auto& v) {
      dst._buffer = v.data();
      dst._length = dst._maximum = static_cast<uint32_t>(v.size());
    };
    seq(s.obs_frame_seq, f.obs);
    s.obs_capture_ns = f.capture_ns;
    s.obs_step = 3;
    s.obs_state_ns = f.capture_ns;
    s.tokens = f.tokens;
    s.dim = f.dim;
    seq(s.data, f.data);
    seq(s.is_image, f.is_image);
    seq(s.valid, f.valid);
    ASSERT_EQ(dds_write(writer_.get(), &s), DDS_RETCODE_OK);
  }
  dds_entity_t writer() const { return writer_.get(); }

 private:
  Entity topic_, writer_;
};

// Writes `f`, waits until the subscriber has taken it, and returns whether poll() delivered.
bool sendAndPoll(RawFeatures& raw, RawFeatures::Frame f, VisionFeatureSubscriber& sub,
                 FeatureIn& out) {
  const uint64_t before = sub.counters().received;
  raw.write(f);
  bool delivered = false;
  const auto until = Clock::now() + std::chrono::seconds(5);
  while (sub.counters().received == before && Clock::now() < until)
    delivered = sub.waitAndPoll(out, DDS_MSECS(20)) || delivered;
  EXPECT_GT(sub.counters().received, before) << "frame never arrived";
  return delivered;
}

TEST(VisionDds, MalformedFeatureFramesAreRejectedWithTheirReason) {
  constexpr uint32_t kDomain = 203;
  auto part = participant(kDomain);
  ASSERT_NE(part, nullptr);
  const VisionTopicNames names = visionTopicNames(prefixFor("malformed"));
  VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits = {8, 6, "r1"};
  auto sub = VisionFeatureSubscriber::create(*part, sc);
  ASSERT_TRUE(sub.ok()) << sub.error();
  RawFeatures raw(*part, names.features);
  ASSERT_TRUE(waitMatched(nullptr, sub.value().get(), 10));
  FeatureIn out;

  RawFeatures::Frame good;
  good.seq = 5;
  ASSERT_TRUE(sendAndPoll(raw, good, *sub.value(), out));
  EXPECT_EQ(out.feature_seq, 5U);

  struct Case {
    const char* what;
    FeatureReject why;
    std::function<void(RawFeatures::Frame&)> breakIt;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Case> cases = {
      {"data one short", FeatureReject::kWrongLength, [](auto& f) { f.data.pop_back(); }},
      {"NaN", FeatureReject::kNonFinite, [nan](auto& f) { f.data[17] = nan; }},
      {"Inf", FeatureReject::kNonFinite,
       [](auto& f) { f.data[0] = std::numeric_limits<float>::infinity(); }},
      {"dim 16 != 8", FeatureReject::kDimMismatch,
       [](auto& f) {
         f.dim = 16;
         f.tokens = 2;
         f.data.resize(32);
         f.is_image.resize(2);
         f.valid.resize(2);
       }},
      {"7 tokens > 6", FeatureReject::kBadTokens,
       [](auto& f) {
         f.tokens = 7;
         f.data.assign(56, 0.1f);
         f.is_image.assign(7, 1);
         f.valid.assign(7, 1);
       }},
      {"0 tokens", FeatureReject::kBadTokens,
       [](auto& f) {
         f.tokens = 0;
         f.data.clear();
         f.is_image.clear();
         f.valid.clear();
       }},
      {"mask value 2", FeatureReject::kBadMask, [](auto& f) { f.valid[2] = 2; }},
      {"is_image short", FeatureReject::kBadMask, [](auto& f) { f.is_image.pop_back(); }},
      {"same seq", FeatureReject::kSeqNotIncreasing, [](auto& f) { f.seq = 5; }},
      {"older seq", FeatureReject::kSeqNotIncreasing, [](auto& f) { f.seq = 4; }},
      {"other robot", FeatureReject::kWrongRobot, [](auto& f) { f.robot = "r2"; }},
      {"no obs frames", FeatureReject::kBadIdentity, [](auto& f) { f.obs.clear(); }},
      {"capture in the future (backbone clock)", FeatureReject::kBadIdentity,
       [](auto& f) { f.capture_ns = base::monotonicNs() + 3'600'000'000'000LL; }},
      {"capture 0", FeatureReject::kBadIdentity, [](auto& f) { f.capture_ns = 0; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    RawFeatures::Frame f;
    f.seq = 6;  // valid next seq: only the broken field makes it fail
    c.breakIt(f);
    const VisionFeatureCounters before = sub.value()->counters();
    EXPECT_FALSE(sendAndPoll(raw, f, *sub.value(), out));
    const VisionFeatureCounters after = sub.value()->counters();
    EXPECT_EQ(after.rejected[static_cast<size_t>(c.why)],
              before.rejected[static_cast<size_t>(c.why)] + 1);
    EXPECT_EQ(after.rejectedTotal(), before.rejectedTotal() + 1);
    EXPECT_EQ(after.delivered, before.delivered);
    EXPECT_EQ(out.feature_seq, 5U);  // the last good frame is untouched
  }
  // Rejected frames did not advance the sequence: 6 is still the next acceptable one.
  good.seq = 6;
  ASSERT_TRUE(sendAndPoll(raw, good, *sub.value(), out));
  EXPECT_EQ(out.feature_seq, 6U);

  // A restarted backbone (new writer) starts its sequence again at 1.
  RawFeatures restarted(*part, names.features);
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (sub.value()->matchedWriters() < 2 && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  good.seq = 1;
  ASSERT_TRUE(sendAndPoll(restarted, good, *sub.value(), out));
  const VisionFeatureCounters c = sub.value()->counters();
  EXPECT_EQ(c.writer_changes, 1U);
  EXPECT_EQ(c.delivered, 3U);
  EXPECT_EQ(c.rejectedTotal(), cases.size());
  for (size_t i = 1; i < kFeatureRejectCount; ++i)
    std::printf("  rejected %-20s %llu\n", toString(static_cast<FeatureReject>(i)),
                static_cast<unsigned long long>(c.rejected[i]));
}

// What the wire bounds already refuse (the writer cannot even serialize it) is still refused
// by the check itself.
TEST(VisionDds, CheckRejectsMoreThanEightObservationFrames) {
  uint64_t obs[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  float data[8] = {};
  uint8_t ones[1] = {1};
  drift_msg_FeatureFrame f{};
  f.feature_seq = 1;
  f.obs_frame_seq = {9, 9, obs, false};
  f.obs_capture_ns = 1;
  f.tokens = 1;
  f.dim = 8;
  f.data = {8, 8, data, false};
  f.is_image = {1, 1, ones, false};
  f.valid = {1, 1, ones, false};
  const VisionFeatureLimits lim{8, 4, ""};
  EXPECT_EQ(checkFeatureFrame(f, lim, 0, 100), FeatureReject::kBadIdentity);
  f.obs_frame_seq._length = 8;
  EXPECT_EQ(checkFeatureFrame(f, lim, 0, 100), FeatureReject::kNone);
  EXPECT_EQ(checkFeatureFrame(f, lim, 1, 100), FeatureReject::kSeqNotIncreasing);
}

TEST(VisionDds, PublisherAndSubscriberRefuseBadInput) {
  auto part = participant(204);
  ASSERT_NE(part, nullptr);
  const VisionTopicNames names = visionTopicNames(prefixFor("badinput"));
  auto pub = VisionObservationPublisher::create(*part, {names.observation});
  ASSERT_TRUE(pub.ok()) << pub.error();
  const std::vector<uint8_t> img(10 * 10 * 3 - 1);
  ObservationIn o;
  o.width = 10;
  o.height = 10;
  o.rgb = img;
  auto r = pub.value()->publish(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("needs 300"), std::string::npos) << r.error();
  const std::vector<uint8_t> ok_img(300);
  o.rgb = ok_img;
  const std::string long_name(65, 'x');
  o.robot = long_name;
  EXPECT_FALSE(pub.value()->publish(o).ok());
  o.robot = "r";
  EXPECT_TRUE(pub.value()->publish(o).ok());
  EXPECT_EQ(pub.value()->published(), 1U);

  VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits.dim = 0;
  EXPECT_FALSE(VisionFeatureSubscriber::create(*part, sc).ok());
  sc.limits = {4096, 2048, ""};
  EXPECT_FALSE(VisionFeatureSubscriber::create(*part, sc).ok());
}

// The tool's bench mode (robot side) against a second instance (backbone side).
TEST(VisionDds, BenchModeCompletesRoundTrips) {
  constexpr uint32_t kDomain = 205;
  const std::string prefix = prefixFor("bench");
  const fs::path dir = tempDir("bench");
  setenv("CYCLONEDDS_URI", ("file://" + kXml).c_str(), 1);
  auto bb = startBackbone(kDomain, prefix, dir / "backbone.log", {"--dim", "64", "--tokens", "9"});
  auto bench = startBackbone(kDomain, prefix, dir / "bench.log",
                             {"--dim", "64", "--tokens", "9", "--bench", "20", "--bench-json",
                              (dir / "bench.json").string()});
  ASSERT_EQ(bench->wait(60), 0) << bench->output() << bb->output();
  const std::string json = drift::test::readFile((dir / "bench.json").string());
  EXPECT_GE(drift::test::jsonNumber(json, "samples"), 15.0) << json;  // best effort: rare loss
  EXPECT_EQ(drift::test::jsonNumber(json, "rejected"), 0.0) << json;
  EXPECT_GT(drift::test::jsonNumber(json, "median_us"), 0.0) << json;
  bb->signal(SIGTERM);
  EXPECT_EQ(bb->wait(10), 0) << bb->output();
}

}  // namespace
}  // namespace drift::comms::dds
