#pragma once
// `telemetry.dds`: driftd's view published over DDS for every HAL (sim, CAN, DDS), on its own
// participant (domain id and Cyclone XML), at its own rate, on topics that are each renamed or
// turned off (docs/telemetry_dds.md). Absent = no DDS telemetry.
//
// The measured and commanded joint states are off unless asked for: a robot's own domain (a
// Unitree robot reads and writes rt/ topics) must not receive rt/joint_states by default.

#include <cstdint>
#include <string>

#include "config/hal_dds.hpp"

namespace drift::config {

struct DdsTelemetryTopics {
  // An empty name is a topic that is not published.
  std::string joint_states;                    // sensor_msgs/JointState, measured
  std::string joint_commands;                  // sensor_msgs/JointState, commanded
  std::string status = "rt/drift/status";      // drift_msgs/Status
  std::string diagnostics = "rt/diagnostics";  // diagnostic_msgs/DiagnosticArray
};

inline constexpr const char* kDefaultJointStatesTopic = "rt/joint_states";
inline constexpr const char* kDefaultJointCommandsTopic = "rt/drift/joint_commands";

struct DdsTelemetryConfig {
  DdsParticipantConfig participant;  // telemetry.dds.domain_id / cyclonedds_config
  double rate_hz = 20.0;             // one sample per topic per period, absolute deadlines
  std::string frame_id;              // JointState header.frame_id; default robot.name
  std::string hardware_id;           // DiagnosticStatus.hardware_id; default robot.name
  DdsTelemetryTopics topics;
  int64_t periodNs() const;
};

}  // namespace drift::config
