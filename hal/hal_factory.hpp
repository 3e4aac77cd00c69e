#pragma once
// Builds the HAL selected by `hal.type` from its config section (non-RT, at start-up).

#include <memory>

#include "config/config.hpp"
#include "hal/robot_hal.hpp"

namespace drift::hal {

Result<std::unique_ptr<RobotHal>> makeHal(const config::Config& cfg);

}  // namespace drift::hal
