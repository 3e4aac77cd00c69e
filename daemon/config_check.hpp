#pragma once
// validateAll: every check of a configuration that a driftd start-up makes before anything
// moves, in one call used by `driftd --check-config`, by start-up (App::configure) and by the
// SIGHUP reload alike, so that whatever start-up refuses --check-config refuses first, with the
// same message. It is config::loadConfig() (every section, typed; see docs/config.md) plus the
// checks that need a data file the config names: the trajectory waypoints, and the head's
// weights (they must load and match the joint count and queue.horizon).

#include <string>

#include "config/config.hpp"

namespace drift::daemon {

Result<config::Config> validateAll(const std::string& path, const config::LoadOptions& opts = {});

}  // namespace drift::daemon
