#include "daemon/config_check.hpp"

#include "hal/mujoco/scene.hpp"
#include "policy/source/trajectory_source.hpp"
#include "policy/worker/planner.hpp"

namespace drift::daemon {

Result<config::Config> validateAll(const std::string& path, const config::LoadOptions& opts) {
  auto cfg = config::loadConfig(path, opts);
  if (!cfg) return cfg;
  if (cfg->policy.source == "trajectory") {
    auto t = policy::loadConfiguredTrajectory(cfg.value());
    if (!t) return makeError(t.error());
  }
  if (cfg->policy.source == "builtin") {
    // The head's weights must load and fit the robot and the horizon; the planner is built and
    // dropped (a start-up builds its own).
    auto p = policy::makePlanner(*cfg->policy.builtin, cfg.value());
    if (!p) return makeError(p.error());
  }
  if (cfg->hal.type == "mujoco") {
    // The MJCF must load and match robot: (MuJoCo's own message for a bad file).
    auto m = hal::loadMjcf(cfg->hal.mujoco->model);
    if (!m) return makeError(m.error());
    auto ix = hal::indexScene(m->get(), cfg->robot, cfg->hal.mujoco->model);
    if (!ix) return makeError(ix.error());
  }
  return cfg;
}

}  // namespace drift::daemon
