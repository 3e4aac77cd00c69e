// drift-mujoco-demo: runs the MuJoCo scene of a driftd config with the scripted expert, without
// driftd (no executor, no queue): the expert's plan sampled every motor tick goes straight to the
// HAL's PD interface. For demonstrations (--csv: one row per action step), for checking a scene
// quickly across seeds, and as the trainer's path to expert data (tools/ reads the CSV).
// Prints one JSON line per seed: success, first success time, contact counters.
#include <cstdio>
#include <fstream>
#include <string>

#include "base/cli.hpp"

#include "config/config.hpp"
#include "hal/mujoco/mujoco_hal.hpp"
#include "hal/mujoco/pick_place_expert.hpp"

namespace {

int runSeed(drift::config::Config cfg, uint64_t seed, double seconds, const std::string& csv) {
  cfg.hal.mujoco->seed = seed;
  cfg.hal.mujoco->cameras.clear();  // physics only: frames come from driftd's HAL
  drift::hal::MujocoHal hal(cfg);
  if (auto r = hal.configure(); !r) {
    std::fprintf(stderr, "drift-mujoco-demo: error: %s\n", r.error().c_str());
    return 1;
  }
  (void)hal.activate();
  auto expert = drift::hal::PickPlaceExpert::create(cfg.hal.mujoco->model, cfg.robot);
  if (!expert) {
    std::fprintf(stderr, "drift-mujoco-demo: error: %s\n", expert.error().c_str());
    return 1;
  }
  drift::hal::SceneTruth truth;
  (void)hal.truth().read(truth);
  auto plan = expert.value()->plan(truth, cfg.policy.mujoco_expert.speed);
  if (!plan) {
    std::fprintf(stderr, "drift-mujoco-demo: seed %llu: %s\n",
                 static_cast<unsigned long long>(seed), plan.error().c_str());
    return 1;
  }
  const size_t n = cfg.robot.joints.size();
  std::ofstream out;
  if (!csv.empty()) {
    out.open(csv);
    out << "t";
    for (const auto& j : cfg.robot.joints)
      out << ",q_" << j.name;
    for (const auto& j : cfg.robot.joints)
      out << ",cmd_" << j.name;
    out << ",cube_x,cube_y,cube_z,success\n";
    out.precision(17);
  }
  drift::hal::Command cmd;
  cmd.joints = static_cast<uint32_t>(n);
  for (size_t i = 0; i < n; ++i) {
    cmd.kp[i] = cfg.robot.joints[i].kp;
    cmd.kd[i] = cfg.robot.joints[i].kd;
  }
  drift::hal::RobotState st;
  const auto ticks = static_cast<uint64_t>(seconds * cfg.rates.motorHz());
  for (uint64_t k = 0; k < ticks; ++k) {
    const double t = static_cast<double>(k) / cfg.rates.motorHz();
    drift::hal::sampleExpertPlan(plan.value(), t, cmd.position.data());
    (void)hal.read(st);
    (void)hal.write(cmd);
    if (out.is_open() && k % cfg.rates.ticks_per_step == 0) {
      (void)hal.truth().read(truth);
      out << t;
      for (size_t i = 0; i < n; ++i)
        out << ',' << st.position[i];
      for (size_t i = 0; i < n; ++i)
        out << ',' << cmd.position[i];
      out << ',' << truth.cube_pos[0] << ',' << truth.cube_pos[1] << ',' << truth.cube_pos[2] << ','
          << truth.success << '\n';
    }
  }
  (void)hal.truth().read(truth);
  std::printf(
      "{\"seed\": %llu, \"success\": %s, \"first_success_s\": %.3f, \"cube\": [%.4f, %.4f, "
      "%.4f], \"finger_cube_ticks\": %llu, \"grasp_ticks\": %llu, \"max_contacts\": %u}\n",
      static_cast<unsigned long long>(seed), truth.success != 0 ? "true" : "false",
      truth.first_success_time, truth.cube_pos[0], truth.cube_pos[1], truth.cube_pos[2],
      static_cast<unsigned long long>(truth.contact_ticks),
      static_cast<unsigned long long>(truth.grasp_ticks), truth.max_contacts);
  (void)hal.deactivate();
  return truth.success != 0 ? 0 : 4;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path;
  uint64_t seed = 0;
  uint64_t seeds = 1;
  double seconds = 12.0;
  std::string csv;
  CLI::App cli("drift-mujoco-demo: the scripted expert on a driftd MuJoCo config, offline",
               "drift-mujoco-demo");
  cli.add_option("--config", config_path, "driftd config with hal.type mujoco")->required();
  cli.add_option("--seed", seed, "first seed (default: hal.mujoco.seed)");
  cli.add_option("--seeds", seeds, "number of consecutive seeds (default 1)");
  cli.add_option("--seconds", seconds, "simulated seconds per seed (default 12)");
  cli.add_option("--csv", csv, "write one row per action step (single seed only)");
  CLI11_PARSE(cli, argc, argv);
  auto cfg = drift::config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "drift-mujoco-demo: error: %s\n", cfg.error().c_str());
    return 1;
  }
  if (!cfg->hal.mujoco) {
    std::fprintf(stderr, "drift-mujoco-demo: error: %s has no hal.mujoco section\n",
                 cfg->file.c_str());
    return 1;
  }
  if (cli.count("--seed") == 0) seed = cfg->hal.mujoco->seed;
  int failures = 0;
  for (uint64_t s = seed; s < seed + seeds; ++s) {
    const int rc = runSeed(cfg.value(), s, seconds, seeds == 1 ? csv : std::string());
    if (rc == 1) return 1;
    failures += rc != 0 ? 1 : 0;
  }
  std::printf("{\"seeds\": %llu, \"successes\": %llu}\n", static_cast<unsigned long long>(seeds),
              static_cast<unsigned long long>(seeds - static_cast<uint64_t>(failures)));
  return failures == 0 ? 0 : 4;
}
