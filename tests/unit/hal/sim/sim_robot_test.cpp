// The simulated robot (hal/sim).
#include <gtest/gtest.h>

#include <cmath>

#include "hal/sim/sim_robot.hpp"
#include "tests/support/test_config.hpp"

namespace drift::hal {
namespace {

TEST(SimRobot, StepResponseConvergesAndIsDeterministic) {
  const config::Config cfg = test::smallConfig();
  auto run = [&](uint64_t seed) {
    config::SimConfig sc = cfg.hal.sim;
    sc.seed = seed;
    sc.position_noise = 0.001;
    hal::SimRobot sim(cfg.robot, sc, 500.0);
    EXPECT_TRUE(sim.configure().ok());
    EXPECT_TRUE(sim.activate().ok());
    hal::Command c;
    c.joints = 3;
    for (uint32_t j = 0; j < 3; ++j) {
      c.position[j] = 0.3;
      c.kp[j] = cfg.robot.joints[j].kp;
      c.kd[j] = cfg.robot.joints[j].kd;
    }
    hal::RobotState s;
    double sum = 0;
    for (int i = 0; i < 1000; ++i) {
      EXPECT_EQ(sim.read(s), hal::HalStatus::kOk);
      sum += s.position[0];
      EXPECT_EQ(sim.write(c), hal::HalStatus::kOk);
    }
    EXPECT_NEAR(sim.trueState().position[0], 0.3, 1e-3);
    EXPECT_NEAR(sim.trueState().velocity[0], 0.0, 1e-2);
    return sum;
  };
  EXPECT_EQ(run(5), run(5));
  EXPECT_NE(run(5), run(6));
}

TEST(SimRobot, CommandLatencyDelaysTheEffect) {
  const config::Config cfg = test::smallConfig();
  config::SimConfig sc = cfg.hal.sim;
  sc.command_latency_ticks = 3;
  hal::SimRobot sim(cfg.robot, sc, 500.0);
  ASSERT_TRUE(sim.configure().ok());
  ASSERT_TRUE(sim.activate().ok());
  hal::Command c;
  c.joints = 3;
  c.position[0] = 1.0;
  c.kp[0] = 100.0;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(sim.write(c), hal::HalStatus::kOk);
    EXPECT_EQ(sim.trueState().position[0], 0.0) << i;
  }
  ASSERT_EQ(sim.write(c), hal::HalStatus::kOk);
  EXPECT_GT(sim.trueState().position[0], 0.0);
}

TEST(SimRobot, DampModeAndLimitsAndWrongJointCount) {
  const config::Config cfg = test::smallConfig();
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, 500.0);
  hal::Command c;
  c.joints = 3;
  EXPECT_EQ(sim.write(c), hal::HalStatus::kError);  // not active
  ASSERT_TRUE(sim.configure().ok());
  ASSERT_TRUE(sim.activate().ok());
  c.joints = 2;
  EXPECT_EQ(sim.write(c), hal::HalStatus::kError);
  c.joints = 3;
  c.effort[2] = 20.0;  // push joint c into its hard stop at +1
  for (int i = 0; i < 500; ++i)
    sim.write(c);
  EXPECT_EQ(sim.trueState().position[2], 1.0);
  sim.setFault(true);
  hal::RobotState s;
  EXPECT_EQ(sim.read(s), hal::HalStatus::kFault);
}

}  // namespace
}  // namespace drift::hal
