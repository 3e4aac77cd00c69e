#pragma once
// Typed `hal.dds` section: which wire profile the robot speaks, the DDS domain and Cyclone XML
// config, topics, QoS, timeouts and the profile-specific joint mapping. See docs/dds.md.

#include <cstdint>
#include <string>
#include <vector>

#include "comms/dds/participant.hpp"
#include "comms/dds/qos.hpp"
#include "config/config.hpp"

namespace drift::hal {

enum class WireProfileKind : uint8_t { kUnitreeHg, kUnitreeGo, kRos2Control, kDriftNative };
enum class ForeignWriterPolicy : uint8_t { kFault, kCount };

struct DdsHalConfig {
  WireProfileKind profile = WireProfileKind::kDriftNative;
  comms::dds::ParticipantConfig participant;
  std::string command_topic;  // defaults per profile (rt/lowcmd, rt/<controller>/commands, ...)
  std::string state_topic;
  comms::dds::QosSpec command_qos;
  comms::dds::QosSpec state_qos;
  double state_timeout_s = 0.1;     // state older than this -> HalStatus::kStale
  double activate_timeout_s = 5.0;  // activate() waits this long for the first valid state
  uint32_t command_ring = 8;        // RT -> DDS thread ring slots
  double max_clock_jump_s = 0.1;    // source-vs-local clock disagreement counted as a jump
  ForeignWriterPolicy foreign_command_writer = ForeignWriterPolicy::kFault;
  // unitree_hg / unitree_go
  std::vector<uint32_t> motor_index;  // wire motor slot of each robot joint (default 0..N-1)
  uint8_t mode_pr = 0;                // hg: 0 = PR (pitch/roll) ankle mode
  // ros2_control
  std::string controller = "forward_position_controller";
  std::vector<std::string> command_joints;  // controller's joint order (default: robot order)
};

// Parses cfg.hal.dds (strict: unknown keys are errors naming file:line:col and key path).
Result<DdsHalConfig> parseDdsHalConfig(const config::Config& cfg);

uint32_t motorSlots(WireProfileKind k);  // 35 (hg), 20 (go), kMaxJoints otherwise
const char* toString(WireProfileKind k);

}  // namespace drift::hal
