// The RT path of the DDS HAL (read() and write() on the executor thread) allocates nothing,
// while the DDS threads behind it are busy sending and receiving.

#include <gtest/gtest.h>

#include "hal/dds/dds_hal.hpp"
#include "tests/support/alloc_guard.hpp"
#include "tests/unit/hal/dds/dds_test_support.hpp"

namespace drift::hal {
namespace {

class DdsHalAlloc : public ::testing::TestWithParam<std::pair<const char*, uint32_t>> {};

TEST_P(DdsHalAlloc, ReadAndWriteAllocateNothing) {
  if (!drift::test::allocCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable";
  test::useLoopbackEnv();
  test::Spec s;
  s.profile = GetParam().first;
  s.domain = GetParam().second;
  const auto cfg = test::makeConfig(s);
  test::PeerRunner peer(cfg, PeerOptions{});
  auto hal = test::makeHal(cfg);
  ASSERT_TRUE(hal->configure().ok());
  ASSERT_TRUE(hal->activate().ok());
  Command cmd{};
  cmd.joints = 3;
  cmd.mode = CommandMode::kPosition;
  RobotState st{};
  uint64_t ok = 0, allocs = 0;
  for (int i = 0; i < 2000; ++i) {
    drift::test::AllocGuard guard;
    if (hal->read(st) == HalStatus::kOk) ++ok;
    // Around the measured pose: the HAL withholds a first command that would be a step.
    for (uint32_t k = 0; k < cmd.joints; ++k)
      cmd.position[k] = st.position[k] + (k == 0 ? 1e-5 * (i % 100) : 0.0);
    (void)hal->write(cmd);
    allocs += guard.count();
    if (i % 4 == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  EXPECT_EQ(allocs, 0U);
  EXPECT_GT(ok, 0U) << "states must have arrived while measuring";
  EXPECT_GT(hal->counters().commands_written, 0U);
  ASSERT_TRUE(hal->deactivate().ok());
}

INSTANTIATE_TEST_SUITE_P(Profiles, DdsHalAlloc,
                         ::testing::Values(std::make_pair("unitree_hg", 90),
                                           std::make_pair("ros2_control", 91),
                                           std::make_pair("drift_native", 92)),
                         [](const auto& tp) { return std::string(tp.param.first); });

}  // namespace
}  // namespace drift::hal
