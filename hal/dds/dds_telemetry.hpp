#pragma once
// Telemetry endpoints for a driftd instance (comms::dds::TelemetryPublisher): the same DDS
// domain and Cyclone config as the DDS HAL, joint names from the robot. The measured joint
// states go to rt/joint_states — except with the ros2_control profile, where the robot itself
// publishes that topic (and the HAL subscribes to it): there they go to rt/drift/joint_states.

#include "comms/dds/telemetry_publisher.hpp"
#include "config/config.hpp"

namespace drift::hal {

// Non-RT. Fails when hal.type is not dds or hal.dds does not parse.
Result<comms::dds::TelemetryConfig> ddsTelemetryConfig(const config::Config& cfg);

}  // namespace drift::hal
