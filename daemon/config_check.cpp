#include "daemon/config_check.hpp"

#include "policy/source/trajectory_source.hpp"

namespace drift::daemon {

Result<config::Config> validateAll(const std::string& path, const config::LoadOptions& opts) {
  auto cfg = config::loadConfig(path, opts);
  if (!cfg) return cfg;
  if (cfg->policy.source == "trajectory") {
    auto t = policy::loadConfiguredTrajectory(cfg.value());
    if (!t) return makeError(t.error());
  }
  return cfg;
}

}  // namespace drift::daemon
