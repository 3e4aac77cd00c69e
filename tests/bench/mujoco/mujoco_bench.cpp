// MuJoCo HAL benchmarks (BENCHMARKS.md "MuJoCo HAL"): the cost of one motor tick of physics
// (hal.mujoco.substeps steps, contacts included: the expert's pick and place runs), the cost of
// one offscreen frame at the configured size per camera (EGL surfaceless, Mesa llvmpipe), and
// the real-time factor of the HAL ticking as fast as it can at 1 kHz with its cameras on (the
// render thread renders what it can; the frames it missed are reported).
//   drift_mujoco_bench [--config config/mujoco-pick.yaml] [--seconds 12] [--frames 60]
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "base/cli.hpp"
#include "base/clock.hpp"
#include "config/config.hpp"
#include "hal/mujoco/mujoco_hal.hpp"
#include "hal/mujoco/offscreen.hpp"
#include "hal/mujoco/pick_place_expert.hpp"

namespace {

using drift::base::monotonicNs;

double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<size_t>(p * static_cast<double>(v.size() - 1))];
}

struct RunResult {
  double wall_s = 0.0;
  double sim_s = 0.0;
  std::vector<double> tick_us;
  drift::hal::MujocoRenderStats render;
  bool success = false;
};

RunResult runExpert(drift::config::Config cfg, double seconds, bool cameras) {
  if (!cameras) cfg.hal.mujoco->cameras.clear();
  cfg.hal.mujoco->observation_board = "/drift-mujoco-bench-" + std::to_string(getpid());
  drift::hal::MujocoHal hal(cfg);
  RunResult out;
  if (auto r = hal.configure(); !r) {
    std::fprintf(stderr, "error: %s\n", r.error().c_str());
    std::exit(1);
  }
  if (auto r = hal.activate(); !r) {
    std::fprintf(stderr, "error: %s\n", r.error().c_str());
    std::exit(1);
  }
  auto ex = drift::hal::PickPlaceExpert::create(cfg.hal.mujoco->model, cfg.robot);
  drift::hal::SceneTruth t;
  (void)hal.truth().read(t);
  auto plan = ex.value()->plan(t, 1.0);
  drift::hal::Command cmd;
  cmd.joints = static_cast<uint32_t>(cfg.robot.joints.size());
  for (size_t i = 0; i < cfg.robot.joints.size(); ++i) {
    cmd.kp[i] = cfg.robot.joints[i].kp;
    cmd.kd[i] = cfg.robot.joints[i].kd;
  }
  drift::hal::RobotState st;
  const auto ticks = static_cast<uint64_t>(seconds * cfg.rates.motorHz());
  out.tick_us.reserve(ticks);
  const int64_t t0 = monotonicNs();
  for (uint64_t k = 0; k < ticks; ++k) {
    drift::hal::sampleExpertPlan(plan.value(), static_cast<double>(k) / cfg.rates.motorHz(),
                                 cmd.position.data());
    const int64_t a = monotonicNs();
    (void)hal.read(st);
    (void)hal.write(cmd);
    out.tick_us.push_back(static_cast<double>(monotonicNs() - a) / 1e3);
  }
  out.wall_s = static_cast<double>(monotonicNs() - t0) / 1e9;
  out.sim_s = seconds;
  (void)hal.truth().read(t);
  out.success = t.success != 0;
  (void)hal.deactivate();
  out.render = hal.renderStats();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = "config/mujoco-pick.yaml";
  double seconds = 12.0;
  int frames = 60;
  CLI::App cli("drift_mujoco_bench: physics, render and real-time factor of the MuJoCo HAL");
  cli.add_option("--config", config_path, "driftd config with hal.type mujoco");
  cli.add_option("--seconds", seconds, "simulated seconds per run");
  cli.add_option("--frames", frames, "frames per camera for the render cost");
  CLI11_PARSE(cli, argc, argv);
  auto cfg = drift::config::loadConfig(config_path);
  if (!cfg || !cfg->hal.mujoco) {
    std::fprintf(stderr, "error: %s\n", cfg ? "no hal.mujoco section" : cfg.error().c_str());
    return 1;
  }
  const auto& mj = *cfg->hal.mujoco;

  // 1. Physics only.
  const RunResult phys = runExpert(cfg.value(), seconds, false);
  std::printf("physics: %u substeps/tick, %.1f s simulated in %.2f s wall (RTF %.1f), task %s\n",
              mj.substeps, phys.sim_s, phys.wall_s, phys.sim_s / phys.wall_s,
              phys.success ? "success" : "FAILED");
  std::printf("physics tick (read+write): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              pct(phys.tick_us, 0.5), pct(phys.tick_us, 0.99), pct(phys.tick_us, 1.0));

  // 2. Render cost per camera: the same frames the render thread draws, on this thread.
  auto egl = drift::hal::EglContext::create();
  if (!egl) {
    std::fprintf(stderr, "error: %s\n", egl.error().c_str());
    return 1;
  }
  std::printf("renderer: %s\n", egl.value()->renderer().c_str());
  auto model = drift::hal::loadMjcf(mj.model);
  auto fr = drift::hal::FrameRenderer::create(model->get(), mj.cameras.front().width,
                                              mj.cameras.front().height);
  if (!fr) {
    std::fprintf(stderr, "error: %s\n", fr.error().c_str());
    return 1;
  }
  std::vector<uint8_t> rgb(static_cast<size_t>(mj.cameras.front().width) *
                           mj.cameras.front().height * 3);
  std::vector<double> qpos(model.value()->qpos0, model.value()->qpos0 + model.value()->nq);
  for (const auto& c : mj.cameras) {
    const int id = fr.value()->cameraId(c.name).value();
    fr.value()->render(id, qpos.data(), rgb);  // first frame compiles the shaders
    std::vector<double> ms;
    for (int i = 0; i < frames; ++i) {
      qpos[0] = 0.01 * i;  // a new pose each frame
      const int64_t a = monotonicNs();
      fr.value()->render(id, qpos.data(), rgb);
      ms.push_back(static_cast<double>(monotonicNs() - a) / 1e6);
    }
    std::printf("render %-6s %ux%u: p50 %.2f ms, p95 %.2f ms per frame (%d frames)\n",
                c.name.c_str(), c.width, c.height, pct(ms, 0.5), pct(ms, 0.95), frames);
  }
  fr.value().reset();
  egl.value().reset();

  // 3. Real-time factor with the cameras on.
  const RunResult cam = runExpert(cfg.value(), seconds, true);
  const double wanted = [&] {
    double f = 0.0;
    for (const auto& c : mj.cameras)
      f += c.fps * seconds;
    return f;
  }();
  std::printf(
      "with %zu cameras at %.0f fps: %.1f s simulated in %.2f s wall (RTF %.2f), %llu of %.0f "
      "frames rendered, %llu dropped, %.2f ms per frame in the render thread\n",
      mj.cameras.size(), mj.cameras.empty() ? 0.0 : mj.cameras.front().fps, cam.sim_s, cam.wall_s,
      cam.sim_s / cam.wall_s, static_cast<unsigned long long>(cam.render.frames), wanted,
      static_cast<unsigned long long>(cam.render.dropped), cam.render.mean_render_ms);
  return 0;
}
