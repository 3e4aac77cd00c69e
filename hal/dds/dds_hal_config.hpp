#pragma once
// The DDS HAL's configuration types. `hal.dds` is parsed and validated by config::loadConfig()
// (config/hal_dds.hpp); the HAL, the telemetry bridge and the test peer take the typed section.

#include "comms/dds/participant.hpp"
#include "comms/dds/qos.hpp"
#include "config/config.hpp"
#include "config/hal_dds.hpp"

namespace drift::hal {

using config::DdsHalConfig;
using config::ForeignWriterPolicy;
using config::motorSlots;
using config::toString;
using config::WireProfileKind;

}  // namespace drift::hal
