#pragma once
// The inference worker's configuration types. `policy.builtin` (with policy.features) is parsed
// and validated by config::loadConfig() (config/policy_builtin.hpp); the worker takes the typed
// section.

#include "config/config.hpp"
#include "config/policy_builtin.hpp"
#include "policy/features/feature_config.hpp"
#include "policy/worker/delay_estimator.hpp"

namespace drift::policy {

using config::GovernorConfig;
using config::GovernorPolicy;
using config::HandoffStrategy;
using config::LatencyInjection;
using config::LatencyMode;
using config::PrefixPolicy;
using config::SceneConfig;
using config::toString;
using config::TriggerMode;
using config::WorkerConfig;

}  // namespace drift::policy
