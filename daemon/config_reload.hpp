#pragma once
// What a SIGHUP may change in a running driftd, and what it may not.
//
// The executor, the safety filter, the shm segment, the HAL, the chunk source, the cameras and
// the feature source are sized and configured once: joint limits, gains, rates, the queue
// geometry and every HAL/policy/camera key are therefore NOT live: changing them needs a restart
// (the safety filter must never see limits change under a moving robot). What is live is what
// only the non-RT supervisor reads, and it is listed once, in kLiveKeys (config_reload.cpp):
//   logging.level, telemetry.status_period_s
// The diff walks every key path of both files (Config::key_values), so a changed key is either
// applied (it is in kLiveKeys) or refused by its path; none can change unnoticed.

#include <string>
#include <vector>

#include "config/config.hpp"

namespace drift::daemon {

struct ReloadPlan {
  std::vector<std::string> applied;  // live key paths whose value changed
  std::vector<std::string> refused;  // changed key paths that need a restart
};

// The key paths that SIGHUP applies in a running driftd (docs/operations.md).
std::vector<std::string> liveKeys();

// Every key path whose value differs between `running` and `loaded` (added, removed or changed;
// numbers compare by value, so 30 and 30.0 are the same), split into live and refused.
ReloadPlan planReload(const config::Config& running, const config::Config& loaded);

// Copies the values of the applied keys of `plan` from `loaded` into `running`.
void applyLive(const ReloadPlan& plan, const config::Config& loaded, config::Config& running);

// Joins keys as "a, b, c".
std::string joinKeys(const std::vector<std::string>& keys);

}  // namespace drift::daemon
