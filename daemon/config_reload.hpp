#pragma once
// What a SIGHUP may change in a running driftd, and what it may not.
//
// The executor, the safety filter, the shm segment and the HAL are sized and configured once;
// joint limits, gains, rates, the queue geometry and the HAL/policy sections are therefore NOT
// live: changing them needs a restart (the safety filter must never see limits change under a
// moving robot). What is reloadable is what only the non-RT supervisor reads:
//   logging.level, telemetry.status_period_s
// A reload applies the reloadable keys that changed and refuses the others, naming each key.

#include <string>
#include <vector>

#include "config/config.hpp"

namespace drift::daemon {

struct ReloadPlan {
  std::vector<std::string> applied;  // reloadable keys whose value changed
  std::vector<std::string> refused;  // changed keys that need a restart
};

// Keys whose values differ between `running` and `loaded` (file/path fields excluded).
ReloadPlan planReload(const config::Config& running, const config::Config& loaded);

// Joins keys as "a, b, c".
std::string joinKeys(const std::vector<std::string>& keys);

}  // namespace drift::daemon
