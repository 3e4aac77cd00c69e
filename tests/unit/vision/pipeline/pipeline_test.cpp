// driftd's BoardFeatures as the worker's FeatureProvider, fed as drift-vision feeds it: real
// capture threads (pattern source) write the observation board, opened by name as another
// process opens it, paired with the state board; features written through the shm feature
// board are handed out only when every camera is fresh and the features' observation is
// young enough; malformed board contents are rejected (docs/vision.md).
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "base/clock.hpp"
#include "policy/features/board_features.hpp"
#include "rt/shm_segment.hpp"
#include "rt/state_board.hpp"
#include "tests/support/test_config.hpp"
#include "vision/pipeline/observation_writer.hpp"
#include "vision/sensors/camera.hpp"

namespace drift::vision {
namespace {

// driftd's side of the boards (policy/features/).
using policy::BoardFeatures;
using policy::FeatureGate;
using policy::FeatureSourceConfig;
using policy::FeatureView;

constexpr uint32_t kDim = 8;

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string y = test::smallConfigYaml();
    y = y.substr(0, y.find("policy:"));
    shm_ = test::uniqueShmName("vp");
    y += "cameras:\n"
         "  - {name: front, source: {type: pattern}, width: 64, height: 48, fps: 50,\n"
         "     preprocess: {width: 16, height: 16}, max_staleness_s: 2.0}\n"
         "  - {name: wrist, source: {type: pattern}, width: 64, height: 48, fps: 50,\n"
         "     preprocess: {width: 16, height: 16}, max_staleness_s: 2.0}\n"
         "policy:\n  source: external\n  features:\n    source: shm\n"
         "    max_observation_age_s: 1.0\n    max_tokens: 6\n"
         "    observation_board: " +
         shm_ + ".obs\n    feature_board: " + shm_ + ".feat\n";
    auto c = config::parseConfig(y, "vp.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    cfg_ = c.value();
    const FeatureSourceConfig* f = &cfg_.policy.features;
    auto seg = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg_));
    ASSERT_TRUE(seg.ok()) << seg.error();
    seg_.emplace(std::move(seg.value()));
    writeState(5);
    auto p = BoardFeatures::create(cfg_, *f, kDim);
    ASSERT_TRUE(p.ok()) << p.error();
    p_ = std::move(p.value());
    // drift-vision's side: the board by name, writable, the cameras' threads writing it.
    auto o = ObservationBoard::open(shm_ + ".obs", BoardAccess::kWrite);
    ASSERT_TRUE(o.ok()) << o.error();
    vision_obs_.emplace(std::move(o.value()));
    writer_ = std::make_unique<ObservationWriter>(*vision_obs_, seg_->state(),
                                                  static_cast<uint32_t>(cfg_.robot.joints.size()));
    const std::vector<vision::CameraConfig>& cams = cfg_.cameras;
    for (uint32_t i = 0; i < cams.size(); ++i) {
      cams_.push_back(std::make_unique<vision::CameraCapture>(i, cams.at(i), *writer_));
      ASSERT_TRUE(cams_.back()->start().ok());
    }
    auto w = FeatureBoard::open(shm_ + ".feat", BoardAccess::kWrite);
    ASSERT_TRUE(w.ok()) << w.error();
    backbone_.emplace(std::move(w.value()));
    // Both cameras deliver (bounded wait: a slow machine only makes this take longer).
    for (int i = 0; i < 1000 && !(frame(0).frame_seq > 2 && frame(1).frame_seq > 2); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_GT(frame(0).frame_seq, 2U) << p_->statsJson() << cams_[0]->statsJson();
    ASSERT_GT(frame(1).frame_seq, 2U);
  }
  void TearDown() override { stopCameras(); }
  void stopCameras() {
    for (auto& c : cams_)
      c->stop();
  }
  void writeState(int64_t step) {
    hal::RobotState s;
    s.joints = 3;
    s.stamp_ns = base::monotonicNs();
    s.position[0] = 0.25;
    s.position[1] = -0.5;
    s.position[2] = 0.125;
    const double cmd[3] = {0, 0, 0};
    rt::StateBoard(seg_->state()).writeFromRT(s, cmd, static_cast<uint64_t>(step) * 10, step);
  }
  // Camera c's newest frame (frame_seq 0 while it has none).
  ObservationMeta frame(uint32_t c) {
    ObservationMeta m;
    if (p_->observations().readLatest(c, m, {}) != BoardStatus::kOk) m = ObservationMeta{};
    return m;
  }
  // Features computed "from" the current frames, token i coordinate j = seq + i + j / 10.
  BoardStatus writeFeatures(int64_t capture_shift_ns = 0, float poison = 0.0f) {
    std::array<ObservationMeta, 2> f{frame(0), frame(1)};
    FeatureMeta m = featureMetaFrom(f);
    m.obs_capture_ns += capture_shift_ns;
    m.tokens = 5;
    m.dim = kDim;
    const uint64_t seq = backbone_->latestSeq() + 1;
    std::vector<float> t(5 * kDim);
    for (size_t i = 0; i < 5; ++i)
      for (size_t j = 0; j < kDim; ++j)
        t[i * kDim + j] =
            static_cast<float>(seq) + static_cast<float>(i) + 0.1f * static_cast<float>(j) + poison;
    const std::vector<uint8_t> img{1, 1, 1, 1, 0}, valid{1, 1, 1, 1, 1};
    return backbone_->write(m, t, img, valid);
  }

  config::Config cfg_;
  std::string shm_;
  std::optional<rt::ShmSegment> seg_;
  std::unique_ptr<BoardFeatures> p_;
  std::optional<ObservationBoard> vision_obs_;
  std::unique_ptr<ObservationWriter> writer_;
  std::vector<std::unique_ptr<vision::CameraCapture>> cams_;
  std::optional<FeatureBoard> backbone_;
};

TEST_F(PipelineTest, FramesArePairedWithTheRobotState) {
  const ObservationMeta m = frame(0);
  EXPECT_EQ(m.step, 5);
  EXPECT_EQ(m.joints, 3U);
  EXPECT_EQ(m.q[0], 0.25);
  EXPECT_EQ(m.q[1], -0.5);
  EXPECT_EQ(m.q[2], 0.125);
  EXPECT_GT(m.capture_ns, m.state_ns);  // captured after the (only) state was written
  writeState(9);
  const uint64_t seq = frame(0).frame_seq;
  for (int i = 0; i < 1000 && frame(0).frame_seq < seq + 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(frame(0).step, 9);
}

TEST_F(PipelineTest, NoFeaturesYetStartsNoRequest) {
  FeatureView v;
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kNoFeatures);
}

TEST_F(PipelineTest, FreshFeaturesAreHandedOutWithTheirObservation) {
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  FeatureView v;
  ASSERT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kOk) << p_->lastRefusal();
  EXPECT_EQ(v.feature_seq, 1U);
  ASSERT_EQ(v.tokens.size(), 5U * kDim);
  EXPECT_FLOAT_EQ(v.tokens[0], 1.0f);
  EXPECT_FLOAT_EQ(v.tokens[3 * kDim + 2], 1.0f + 3.0f + 0.2f);
  EXPECT_EQ(v.is_image[4], 0);
  EXPECT_EQ(v.obs_step, 5);
  EXPECT_GT(v.obs_frame_seq0, 0U);
  EXPECT_GT(v.obs_capture_ns, 0);
  // A new write is picked up; its sequence number moves (the head's K/V cache key).
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  ASSERT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kOk);
  EXPECT_EQ(v.feature_seq, 2U);
  EXPECT_FLOAT_EQ(v.tokens[0], 2.0f);
}

TEST_F(PipelineTest, FeaturesFromAnOldObservationAreRefused) {
  ASSERT_EQ(writeFeatures(-5'000'000'000LL), BoardStatus::kOk);  // 5 s before capture
  FeatureView v;
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kStaleFeatures);
  EXPECT_NE(p_->lastRefusal().find("old observation"), std::string::npos);
}

TEST_F(PipelineTest, StaleCameraFramesStartNoRequest) {
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  FeatureView v;
  // 3 s later (max_staleness_s is 2 s), with the cameras stopped: no request on any features.
  stopCameras();
  EXPECT_EQ(p_->acquire(base::monotonicNs() + 3'000'000'000LL, v), FeatureGate::kStaleFrames);
  EXPECT_NE(p_->lastRefusal().find("camera 'front'"), std::string::npos) << p_->lastRefusal();
}

TEST_F(PipelineTest, FeaturesClaimingAnObservationFromTheFutureAreRejected) {
  ASSERT_EQ(writeFeatures(+60'000'000'000LL), BoardStatus::kOk);
  FeatureView v;
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kRejected);
}

TEST_F(PipelineTest, FeaturesOfFramesNeverCapturedAreRejected) {
  std::array<ObservationMeta, 2> f{frame(0), frame(1)};
  FeatureMeta m = featureMetaFrom(f);
  m.obs_frame_seq[1] += 1'000'000;  // e.g. written for another daemon's boards
  m.tokens = 1;
  m.dim = kDim;
  const std::vector<float> t(kDim, 0.5f);
  const std::vector<uint8_t> one{1};
  ASSERT_EQ(backbone_->write(m, t, one, one), BoardStatus::kOk);
  FeatureView v;
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kRejected);
  EXPECT_NE(p_->statsJson().find("\"foreign_frames\":1"), std::string::npos) << p_->statsJson();
}

TEST_F(PipelineTest, MalformedBoardContentsAreRejectedAndNotReused) {
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  FeatureView v;
  ASSERT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kOk);
  // A broken backbone scribbles NaN into the token area of both buffers behind the API.
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  char* base = backbone_->rawBase();
  auto* h = reinterpret_cast<FeatHeader*>(base);
  for (uint64_t b = 0; b < 2; ++b) {
    auto* tok = reinterpret_cast<float*>(base + h->buffers_offset + b * h->buffer_stride +
                                         h->tokens_offset);
    tok[3] = std::nanf("");
  }
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kRejected);
  // The earlier good features are not handed out again in their place.
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kRejected);
  EXPECT_NE(p_->statsJson().find("\"board_nonfinite\":"), std::string::npos);
  // A correct write afterwards is used again.
  ASSERT_EQ(writeFeatures(), BoardStatus::kOk);
  EXPECT_EQ(p_->acquire(base::monotonicNs(), v), FeatureGate::kOk);
}

}  // namespace
}  // namespace drift::vision
