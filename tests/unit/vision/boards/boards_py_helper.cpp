// boards_py_helper OBS_NAME FEAT_NAME: plays the daemon for tests/unit/vision/boards/test_drift_vision.py.
// Creates both boards, writes frames (camera 0: frames 1..3, camera 1: frames 1..2, patterns of
// board_fixture.hpp) and an instruction, prints READY, then waits for the Python backbone to
// write feature_seq 2 and checks it bit-exactly. Exit 0 = everything matched.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "tests/unit/vision/boards/board_fixture.hpp"

using namespace drift::vision;  // NOLINT

namespace {

int fail(const std::string& why) {
  std::printf("FAIL: %s\n", why.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return fail("usage: boards_py_helper OBS_NAME FEAT_NAME");
  ObservationBoardSpec spec;
  spec.cameras = {"front", "wrist"};
  spec.width = 32;
  spec.height = 24;
  spec.joints = 3;
  auto obs = ObservationBoard::create(argv[1], spec);
  if (!obs) return fail(obs.error());
  auto feat = FeatureBoard::create(argv[2], {16, 8});
  if (!feat) return fail(feat.error());
  for (uint32_t cam = 0; cam < 2; ++cam) {
    for (uint64_t seq = 1; seq <= 3 - cam; ++seq) {
      test::fillPixels(obs->beginWrite(cam), cam, seq);
      if (obs->commitWrite(cam, test::obsMeta(cam, seq, 3)) != seq) return fail("commit");
    }
  }
  if (obs->writeInstruction("pick up the red cube") != BoardStatus::kOk) return fail("instr");
  obs->beat(monotonicNs());
  std::printf("READY %d\n", static_cast<int>(::getpid()));
  std::fflush(stdout);

  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (feat->latestSeq() < 2) {
    if (std::chrono::steady_clock::now() > until) return fail("no feature_seq 2 within 20 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  FeatureMeta m;
  std::vector<float> tok(16 * 8);
  std::vector<uint8_t> img(16), val(16);
  const BoardStatus st = feat->read(m, tok, img, val);
  if (st != BoardStatus::kOk) return fail(std::string("read: ") + toString(st));
  if (m.feature_seq != 2) return fail("feature_seq " + std::to_string(m.feature_seq));
  if (m.tokens != 5 || m.dim != 8) return fail("tokens/dim " + std::to_string(m.tokens));
  if (m.n_cameras != 2 || m.obs_frame_seq[0] != 3 || m.obs_frame_seq[1] != 2 ||
      m.obs_frame_seq[2] != 0) {
    return fail("obs_frame_seq");
  }
  if (m.obs_capture_ns != 2001 || m.obs_step != 20 || m.obs_state_ns != 1995) {
    return fail("obs stamps " + std::to_string(m.obs_capture_ns) + " " +
                std::to_string(m.obs_step) + " " + std::to_string(m.obs_state_ns));
  }
  if (m.writer_pid == 0 || m.writer_pid == static_cast<uint32_t>(::getpid())) {
    return fail("writer_pid " + std::to_string(m.writer_pid));
  }
  if (m.written_ns <= 0 || m.written_ns > monotonicNs()) return fail("written_ns");
  if (!test::tokensMatch(tok.data(), 2, 5 * 8)) return fail("tokens differ bit-wise");
  const uint8_t want_img[5] = {1, 1, 1, 0, 0};
  const uint8_t want_val[5] = {1, 1, 1, 1, 0};
  if (std::memcmp(img.data(), want_img, 5) != 0 || std::memcmp(val.data(), want_val, 5) != 0) {
    return fail("masks differ");
  }
  std::printf("OK\n");
  return 0;
}
