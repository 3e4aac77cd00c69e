// The MuJoCo HAL and its scene (hal/mujoco): the MJCF checks against robot:, lock-step
// determinism, the PD interface, the scripted expert and the success detector.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "hal/mujoco/mujoco_hal.hpp"
#include "hal/mujoco/pick_place_expert.hpp"
#include "tests/support/alloc_guard.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift::hal {
namespace {

std::string shippedYaml() {
  std::string s = test::readFile(test::sourceDir() + "/config/mujoco-pick.yaml");
  const std::string rel = "../models/mujoco/pick_place.xml";
  s.replace(s.find(rel), rel.size(), test::sourceDir() + "/models/mujoco/pick_place.xml");
  return s;
}

config::Config shipped(uint64_t seed = 1, bool cameras = false) {
  auto c = config::parseConfig(shippedYaml(), "mujoco-pick.yaml");
  EXPECT_TRUE(c.ok()) << c.error();
  c->hal.mujoco->seed = seed;
  if (!cameras) c->hal.mujoco->cameras.clear();
  return c.value();
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

Result<void> configureWith(const std::string& yaml) {
  auto c = config::parseConfig(yaml, "t.yaml");
  if (!c) return makeError(c.error());
  MujocoHal hal(c.value());
  return hal.configure();
}

// Runs the expert's plan through the HAL's PD interface for `seconds`; returns every tick's
// joint positions (all joints, back to back).
std::vector<double> runExpert(const config::Config& cfg, double seconds, SceneTruth* end) {
  MujocoHal hal(cfg);
  EXPECT_TRUE(hal.configure().ok());
  EXPECT_TRUE(hal.activate().ok());
  auto ex = PickPlaceExpert::create(cfg.hal.mujoco->model, cfg.robot);
  EXPECT_TRUE(ex.ok()) << ex.error();
  SceneTruth t;
  EXPECT_TRUE(hal.truth().read(t));
  auto plan = ex.value()->plan(t, 1.0);
  EXPECT_TRUE(plan.ok()) << plan.error();
  Command cmd;
  const size_t n = cfg.robot.joints.size();
  cmd.joints = static_cast<uint32_t>(n);
  for (size_t i = 0; i < n; ++i) {
    cmd.kp[i] = cfg.robot.joints[i].kp;
    cmd.kd[i] = cfg.robot.joints[i].kd;
  }
  std::vector<double> traj;
  RobotState st;
  const auto ticks = static_cast<uint64_t>(seconds * cfg.rates.motorHz());
  for (uint64_t k = 0; k < ticks; ++k) {
    sampleExpertPlan(plan.value(), static_cast<double>(k) / cfg.rates.motorHz(),
                     cmd.position.data());
    EXPECT_EQ(hal.read(st), HalStatus::kOk);
    EXPECT_EQ(hal.write(cmd), HalStatus::kOk);
    traj.insert(traj.end(), st.position.begin(), st.position.begin() + static_cast<long>(n));
  }
  if (end != nullptr) {
    EXPECT_TRUE(hal.truth().read(*end));
  }
  return traj;
}

TEST(MujocoScene, ShippedSceneMatchesTheShippedRobot) {
  const config::Config cfg = shipped();
  MujocoHal hal(cfg);
  ASSERT_TRUE(hal.configure().ok());
  // The HAL owns the timestep: exactly substeps steps per 1 ms tick.
  EXPECT_DOUBLE_EQ(hal.model()->opt.timestep, 0.001 / cfg.hal.mujoco->substeps);
  // The initial pose is the configured one.
  RobotState st;
  ASSERT_TRUE(hal.activate().ok());
  EXPECT_EQ(hal.read(st), HalStatus::kOk);
  for (size_t i = 0; i < cfg.robot.joints.size(); ++i)
    EXPECT_EQ(st.position[i], cfg.hal.mujoco->initial_position[i]);
}

TEST(MujocoScene, GainMismatchIsAnErrorNamingTheJoint) {
  const std::string y = shippedYaml();
  auto r = configureWith(replaced(y, "kp: 250.0, kd: 15.0", "kp: 251.0, kd: 15.0"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("robot joint 'elbow'"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("kp is 251"), std::string::npos) << r.error();
  r = configureWith(replaced(y, "kp: 40.0,  kd: 2.0", "kp: 40.0,  kd: 2.5"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("robot joint 'wrist_3'"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("kd is 2.5"), std::string::npos) << r.error();
}

TEST(MujocoScene, LimitAndEffortMismatchesAreErrorsNamingTheJoint) {
  const std::string y = shippedYaml();
  auto r =
      configureWith(replaced(y, "position_limits: [-2.0, 2.0]", "position_limits: [-2.0, 1.9]"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("robot joint 'shoulder_lift'"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("range [-2, 2]"), std::string::npos) << r.error();
  r = configureWith(replaced(y, "effort_limit: 15.0", "effort_limit: 14.0"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("robot joint 'gripper'"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("forcerange is -15 15"), std::string::npos) << r.error();
}

TEST(MujocoScene, UnknownJointIsAnError) {
  auto r = configureWith(replaced(shippedYaml(), "{name: wrist_2,", "{name: wrist_twist,"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("robot joint 'wrist_twist': the scene has no actuator"),
            std::string::npos)
      << r.error();
}

TEST(MujocoScene, BadMjcfCarriesMuJoCosMessageWithTheLine) {
  const std::string path = "/tmp/drift-mujoco-bad-" + std::to_string(getpid()) + ".xml";
  std::ofstream(path) << "<mujoco>\n  <worldbody>\n    <geom type=\"bxo\" size=\"1\"/>\n"
                         "  </worldbody>\n</mujoco>\n";
  auto m = loadMjcf(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find(path), std::string::npos) << m.error();
  EXPECT_NE(m.error().find("'bxo'"), std::string::npos) << m.error();
  EXPECT_NE(m.error().find("line 3"), std::string::npos) << m.error();
  EXPECT_EQ(m.error().find('\n'), std::string::npos) << "one line: " << m.error();
  std::remove(path.c_str());
  auto missing = loadMjcf("/nonexistent/scene.xml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("'/nonexistent/scene.xml' is not a readable file"),
            std::string::npos)
      << missing.error();
}

TEST(MujocoConfig, SectionChecks) {
  const std::string y = shippedYaml();
  auto c = config::parseConfig(replaced(y, "  type: mujoco", "  type: sim"), "t.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("'mujoco_expert' plans from the MuJoCo scene's ground truth"),
            std::string::npos)
      << c.error();
  c = config::parseConfig(replaced(y, "substeps: 2", "substeps: 0"), "t.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("hal.mujoco.substeps"), std::string::npos) << c.error();
  c = config::parseConfig(replaced(y, "cube_x: [0.38, 0.52]", "cube_x: [0.52, 0.38]"), "t.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("hal.mujoco.cube_x"), std::string::npos) << c.error();
  c = config::parseConfig(y, "t.yaml", {.shm_name = "/other"});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->hal.mujoco->observation_board, "/other-obs");  // derived from the shm name
  EXPECT_EQ(c->rates.sim_speed, 1.0);
  c = config::parseConfig(y, "t.yaml", {.shm_name = "", .sim_speed = 4.0});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->rates.sim_speed, 4.0);
  // hal.type sim advances per tick too; hardware runs in real time and refuses a factor.
  auto sim =
      config::parseConfig(test::smallConfigYaml(), "t.yaml", {.shm_name = "", .sim_speed = 2.0});
  EXPECT_TRUE(sim.ok()) << sim.error();
  auto can = config::loadConfig(test::sourceDir() + "/config/can-mit.yaml",
                                {.shm_name = "", .sim_speed = 2.0});
  ASSERT_FALSE(can.ok());
  EXPECT_NE(can.error().find("--sim-speed 2.000000: hal.type 'can' runs in real time"),
            std::string::npos)
      << can.error();
}

TEST(MujocoHal, SameSeedGivesBitIdenticalTrajectoriesAndAnotherSeedDoesNot) {
  const auto a = runExpert(shipped(5), 3.0, nullptr);
  const auto b = runExpert(shipped(5), 3.0, nullptr);
  const auto c = runExpert(shipped(6), 3.0, nullptr);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  // Bit for bit: MuJoCo is single-threaded here and the seed fixes the cube's start pose.
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  // Another seed puts the cube elsewhere, so the expert reaches elsewhere.
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(double)), 0);
}

TEST(MujocoHal, ExpertPicksAndPlacesAndTheDetectorSeesIt) {
  for (uint64_t seed : {11U, 12U}) {
    SceneTruth end;
    runExpert(shipped(seed), 10.0, &end);
    EXPECT_EQ(end.success, 1U) << "seed " << seed << " cube at " << end.cube_pos[0] << ", "
                               << end.cube_pos[1] << ", " << end.cube_pos[2];
    EXPECT_EQ(end.finger_contacts, 0U);  // released
    EXPECT_GT(end.grasp_ticks, 2000U);   // carried between the fingers for seconds
    EXPECT_GT(end.first_success_time, 5.0);
    EXPECT_EQ(end.ticks, 10000U);
  }
}

TEST(MujocoHal, NoSuccessWithoutTheExpert) {
  const config::Config cfg = shipped(3);
  MujocoHal hal(cfg);
  ASSERT_TRUE(hal.configure().ok());
  ASSERT_TRUE(hal.activate().ok());
  RobotState st;
  Command hold;
  hold.joints = static_cast<uint32_t>(cfg.robot.joints.size());
  (void)hal.read(st);
  for (size_t i = 0; i < cfg.robot.joints.size(); ++i) {
    hold.position[i] = st.position[i];
    hold.kp[i] = cfg.robot.joints[i].kp;
    hold.kd[i] = cfg.robot.joints[i].kd;
  }
  for (int k = 0; k < 2000; ++k) {
    (void)hal.read(st);
    ASSERT_EQ(hal.write(hold), HalStatus::kOk);
  }
  SceneTruth t;
  ASSERT_TRUE(hal.truth().read(t));
  EXPECT_EQ(t.success, 0U);
  EXPECT_EQ(t.contact_ticks, 0U);
  EXPECT_EQ(t.cube_table_ticks, 2000U);  // the cube rests on the table the whole time
  // Holding under gravity compensation: the arm stays within 1 mrad of its command.
  for (size_t i = 0; i + 1 < cfg.robot.joints.size(); ++i)
    EXPECT_NEAR(st.position[i], hold.position[i], 1e-3) << cfg.robot.joints[i].name;
}

TEST(MujocoHal, DisabledCommandLetsTheArmFallAndDampResistsMotion) {
  config::Config cfg = shipped(3);
  cfg.hal.mujoco->gravity_compensation = false;
  auto fall = [&](CommandMode mode) {
    MujocoHal hal(cfg);
    EXPECT_TRUE(hal.configure().ok());
    EXPECT_TRUE(hal.activate().ok());
    RobotState st;
    (void)hal.read(st);
    const double q0 = st.position[1];
    Command c;
    c.joints = static_cast<uint32_t>(cfg.robot.joints.size());
    c.mode = mode;
    for (size_t i = 0; i < cfg.robot.joints.size(); ++i) {
      c.position[i] = st.position[i];
      c.kp[i] = cfg.robot.joints[i].kp;
      c.kd[i] = cfg.robot.joints[i].kd;
    }
    for (int k = 0; k < 200; ++k) {
      (void)hal.write(c);
      (void)hal.read(st);
    }
    return std::abs(st.position[1] - q0);
  };
  const double held = fall(CommandMode::kPosition);
  const double damped = fall(CommandMode::kDamp);
  const double limp = fall(CommandMode::kDisabled);
  EXPECT_LT(held, 0.05);        // the PD holds against gravity (some sag without compensation)
  EXPECT_GT(limp, 4 * damped);  // the damping gain slows the fall
  EXPECT_GT(damped, held);      // but no stiffness: it does fall
}

TEST(MujocoHal, TickAllocatesNothing) {
  if (!test::allocCountingAvailable()) GTEST_SKIP() << "allocation counting off (sanitizer)";
  const config::Config cfg = shipped(2);
  MujocoHal hal(cfg);
  ASSERT_TRUE(hal.configure().ok());
  ASSERT_TRUE(hal.activate().ok());
  RobotState st;
  Command c;
  c.joints = static_cast<uint32_t>(cfg.robot.joints.size());
  (void)hal.read(st);
  for (size_t i = 0; i < cfg.robot.joints.size(); ++i) {
    c.position[i] = st.position[i] + 0.1;
    c.kp[i] = cfg.robot.joints[i].kp;
    c.kd[i] = cfg.robot.joints[i].kd;
  }
  test::AllocGuard g;
  for (int k = 0; k < 500; ++k) {
    (void)hal.read(st);
    (void)hal.write(c);
  }
  EXPECT_EQ(g.count(), 0U);
}

}  // namespace
}  // namespace drift::hal
