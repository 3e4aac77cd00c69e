#pragma once
// The vision glue's configuration types. `policy.features` is parsed and validated by
// config::loadConfig() (config/features.hpp: the sources sim | builtin | shm | dds); the worker
// and the vision pipeline take the typed section.

#include "config/config.hpp"
#include "config/features.hpp"

namespace drift::policy {

using config::DdsFeatureConfig;
using config::FeatureSourceConfig;
using config::FeatureSourceKind;
using config::toString;

}  // namespace drift::policy
