#pragma once
// The CAN HAL's configuration types. `hal.can` is parsed and validated by config::loadConfig()
// (config/hal_can.hpp: buses, motors, models, the limits and bus-capacity checks); the HAL takes
// the typed section. The names below keep the HAL's own spelling.

#include "config/config.hpp"
#include "config/hal_can.hpp"

namespace drift::hal {

using config::builtinMitModels;
using config::BusLoad;
using config::BusOffRecovery;
using config::CanBusConfig;
using config::CanFaultState;
using config::CanHalConfig;
using config::CanMotorConfig;
using config::CanProtocol;
using config::classicFrameBits;
using config::computeBusLoad;
using config::FeedbackLimits;
using config::kMaxCanBuses;
using config::MitRange;
using config::QuickStopConfig;
using config::StuckEncoderConfig;
using config::toString;

}  // namespace drift::hal
