// Offscreen rendering of the MuJoCo scene (hal/mujoco/offscreen, renderer): EGL surfaceless with
// no display, frames that follow the arm, a golden image, and frames delivered into the
// observation board paired with the robot state of their instant.
//
// Set DRIFT_UPDATE_GOLDEN=1 to rewrite the golden image (after a deliberate scene change).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "base/clock.hpp"
#include "hal/mujoco/mujoco_hal.hpp"
#include "hal/mujoco/offscreen.hpp"
#include "hal/mujoco/renderer.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift::hal {
namespace {

constexpr uint32_t kSide = 224;

config::Config shipped() {
  std::string s = test::readFile(test::sourceDir() + "/config/mujoco-pick.yaml");
  const std::string rel = "../models/mujoco/pick_place.xml";
  s.replace(s.find(rel), rel.size(), test::sourceDir() + "/models/mujoco/pick_place.xml");
  auto c = config::parseConfig(s, "mujoco-pick.yaml", {.shm_name = test::uniqueShmName("mjr")});
  EXPECT_TRUE(c.ok()) << c.error();
  return c.value();
}

double meanAbsDiff(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i)
    s += std::abs(static_cast<int>(a[i]) - static_cast<int>(b[i]));
  return s / static_cast<double>(a.size());
}

std::string goldenPath() {
  return test::sourceDir() + "/tests/unit/hal/mujoco/golden_scene_224.ppm";
}

std::vector<uint8_t> readPpm(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  uint32_t w = 0, h = 0, max = 0;
  f >> magic >> w >> h >> max;
  f.get();
  if (magic != "P6" || w != kSide || h != kSide || max != 255) return {};
  std::vector<uint8_t> px(static_cast<size_t>(w) * h * 3);
  f.read(reinterpret_cast<char*>(px.data()), static_cast<std::streamsize>(px.size()));
  return f ? px : std::vector<uint8_t>{};
}

// The scene at the configured start pose with the cube of seed 1.
struct Scene {
  Scene() : cfg(shipped()) {
    cfg.hal.mujoco->cameras.clear();
    hal = std::make_unique<MujocoHal>(cfg);
    EXPECT_TRUE(hal->configure().ok());
    qpos.assign(hal->data()->qpos, hal->data()->qpos + hal->model()->nq);
  }
  config::Config cfg;
  std::unique_ptr<MujocoHal> hal;
  std::vector<double> qpos;
};

TEST(MujocoRender, FramesFollowTheArmAndMatchTheGoldenImage) {
  auto egl = EglContext::create();
  ASSERT_TRUE(egl.ok()) << egl.error();
  Scene s;
  auto fr = FrameRenderer::create(s.hal->model(), kSide, kSide);
  ASSERT_TRUE(fr.ok()) << fr.error();
  for (const char* cam : {"scene", "wrist"}) {
    auto id = fr.value()->cameraId(cam);
    ASSERT_TRUE(id.ok()) << id.error();
    std::vector<uint8_t> a(kSide * kSide * 3), b(a.size()), again(a.size());
    fr.value()->render(id.value(), s.qpos.data(), a);
    fr.value()->render(id.value(), s.qpos.data(), again);
    EXPECT_EQ(a, again) << cam << ": the same pose renders the same picture";
    std::vector<double> moved = s.qpos;
    moved[s.hal->index().qpos[0]] += 0.4;  // shoulder_pan
    moved[s.hal->index().qpos[2]] -= 0.3;  // elbow
    fr.value()->render(id.value(), moved.data(), b);
    std::printf("%s: mean abs diff after the move %.2f\n", cam, meanAbsDiff(a, b));
    // A moved arm changes a large part of either picture (measured 4.5 levels on average for the
    // scene camera, 25 for the wrist camera, with llvmpipe of Mesa 22.3).
    EXPECT_GT(meanAbsDiff(a, b), 2.0) << cam;
    if (std::string(cam) != "scene") continue;
    if (std::getenv("DRIFT_UPDATE_GOLDEN") != nullptr) {
      std::ofstream f(goldenPath(), std::ios::binary);
      f << "P6\n" << kSide << " " << kSide << "\n255\n";
      f.write(reinterpret_cast<const char*>(a.data()), static_cast<std::streamsize>(a.size()));
    }
    const std::vector<uint8_t> golden = readPpm(goldenPath());
    ASSERT_EQ(golden.size(), a.size()) << "missing or malformed " << goldenPath();
    // Software rendering (Mesa llvmpipe) is deterministic for one Mesa/LLVM build, but another
    // Mesa release or another SIMD width (AVX2 vs SSE paths) may rasterise edge pixels and
    // round lighting differently: a mean bound, not bit equality. 1.0 level of 255 on average
    // is well below the 4.5 of the moved arm, and lets ~200 pixels differ completely (each adds
    // at most 3 * 255 / 150528 = 0.005).
    EXPECT_LT(meanAbsDiff(a, golden), 1.0);
    EXPECT_GT(meanAbsDiff(b, golden), 2.0);
  }
}

TEST(MujocoRender, HalDeliversFramesWithTheStateOfTheirInstant) {
  config::Config cfg = shipped();
  MujocoHal hal(cfg);
  ASSERT_TRUE(hal.configure().ok());
  ASSERT_TRUE(hal.activate().ok());
  auto board = vision::ObservationBoard::open(cfg.hal.mujoco->observation_board);
  ASSERT_TRUE(board.ok()) << board.error();
  ASSERT_EQ(board->cameras(), 2U);
  EXPECT_EQ(board->cameraName(0), "scene");
  EXPECT_EQ(board->cameraName(1), "wrist");
  const size_t n = cfg.robot.joints.size();
  Command c;
  c.joints = static_cast<uint32_t>(n);
  RobotState st;
  (void)hal.read(st);
  for (size_t i = 0; i < n; ++i) {
    c.position[i] = st.position[i];
    c.kp[i] = cfg.robot.joints[i].kp;
    c.kd[i] = cfg.robot.joints[i].kd;
  }
  std::vector<std::vector<double>> q_at_tick{
      std::vector<double>(st.position.begin(), st.position.begin() + n)};
  std::vector<uint8_t> first(board->pixelBytes()), last(board->pixelBytes());
  vision::ObservationMeta meta;
  // 10 fps at 1 kHz: a frame instant every 100 ticks. Wait for each frame before ticking on,
  // so that no instant is dropped and each one can be checked.
  const uint64_t ticks_per_frame = 100;
  for (uint64_t frame = 1; frame <= 5; ++frame) {
    const int64_t until = base::monotonicNs() + 20'000'000'000LL;
    while (board->latestFrameSeq(1) < frame && base::monotonicNs() < until)
      ::usleep(1000);
    ASSERT_EQ(board->latestFrameSeq(1), frame);
    for (uint32_t cam = 0; cam < 2; ++cam) {
      ASSERT_EQ(board->readLatest(
                    cam, meta,
                    frame == 1 && cam == 0 ? std::span<uint8_t>(first) : std::span<uint8_t>(last)),
                vision::BoardStatus::kOk);
      const auto tick = static_cast<size_t>(meta.step) * cfg.rates.ticks_per_step;
      ASSERT_LT(tick, q_at_tick.size());
      EXPECT_EQ(tick, (frame - 1) * ticks_per_frame);
      ASSERT_EQ(meta.joints, n);
      for (size_t i = 0; i < n; ++i)
        EXPECT_EQ(meta.q[i], q_at_tick[tick][i]) << "frame " << frame << " joint " << i;
    }
    c.position[0] += 0.08;  // pan the arm between frames
    for (uint64_t k = 0; k < ticks_per_frame; ++k) {
      (void)hal.write(c);
      (void)hal.read(st);
      q_at_tick.emplace_back(st.position.begin(), st.position.begin() + n);
    }
  }
  EXPECT_GT(meanAbsDiff(first, last), 1.0);  // the scene camera saw the arm pan
  (void)hal.deactivate();
  EXPECT_EQ(hal.renderStats().dropped, 0U);
  EXPECT_GE(hal.renderStats().frames, 10U);
}

}  // namespace
}  // namespace drift::hal
