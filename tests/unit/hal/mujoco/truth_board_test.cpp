// TruthBoard (hal/mujoco/truth_board.hpp): a reader concurrent with the RT writer never sees a
// torn truth.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "hal/mujoco/truth_board.hpp"

namespace drift::hal {
namespace {

TEST(TruthBoard, EmptyUntilWritten) {
  TruthBoard b;
  SceneTruth t;
  EXPECT_FALSE(b.read(t));
  t.ticks = 7;
  t.cube_pos = {1.0, 2.0, 3.0};
  b.writeFromRT(t);
  SceneTruth out;
  ASSERT_TRUE(b.read(out));
  EXPECT_EQ(out.ticks, 7U);
  EXPECT_EQ(out.cube_pos[2], 3.0);
}

TEST(TruthBoard, ConcurrentReadsAreNeverTorn) {
  TruthBoard b;
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    SceneTruth t;
    for (uint64_t k = 1; !stop.load(std::memory_order_relaxed); ++k) {
      t.ticks = k;
      t.sim_time = static_cast<double>(k);
      t.q.fill(static_cast<double>(k));
      t.cube_pos.fill(static_cast<double>(k));
      t.grasp_ticks = k;
      b.writeFromRT(t);
    }
  });
  uint64_t reads = 0;
  uint64_t last = 0;
  SceneTruth t;
  while (reads < 20000) {
    if (!b.read(t)) continue;
    ++reads;
    const auto k = static_cast<double>(t.ticks);
    ASSERT_EQ(t.sim_time, k);
    ASSERT_EQ(t.q.front(), k);
    ASSERT_EQ(t.q.back(), k);
    ASSERT_EQ(t.cube_pos[1], k);
    ASSERT_EQ(t.grasp_ticks, t.ticks);
    ASSERT_GE(t.ticks, last);  // latest value: never older than what was read before
    last = t.ticks;
  }
  stop.store(true);
  writer.join();
}

}  // namespace
}  // namespace drift::hal
