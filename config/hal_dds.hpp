#pragma once
// `hal.dds`: which wire profile the robot speaks, the DDS domain and Cyclone XML config, topics,
// QoS, timeouts and the profile-specific joint mapping (docs/dds.md). Parsed and validated by
// config::loadConfig() with the robot of the same file.
//
// The QoS and participant value types are configuration vocabulary (their YAML form is part of
// the schema); comms/dds uses them by alias and turns them into Cyclone QoS objects.

#include <cstdint>
#include <string>
#include <vector>

namespace drift::config {

enum class DdsQosProfile : uint8_t { kCommand, kState, kTelemetry };
enum class DdsReliability : uint8_t { kBestEffort, kReliable };
enum class DdsDurability : uint8_t { kVolatile, kTransientLocal };

struct DdsQos {
  DdsReliability reliability = DdsReliability::kBestEffort;
  uint32_t depth = 1;  // keep-last depth
  DdsDurability durability = DdsDurability::kVolatile;
  bool operator==(const DdsQos&) const = default;
};

// command/state: best-effort, keep-last 1; telemetry: reliable, keep-last 10 (comms/dds/qos.hpp).
DdsQos defaultDdsQos(DdsQosProfile p);

struct DdsParticipantConfig {
  uint32_t domain_id = 0;
  std::string config_file;  // absolute path of a Cyclone XML file; empty = CYCLONEDDS_URI
};

enum class WireProfileKind : uint8_t { kUnitreeHg, kUnitreeGo, kRos2Control, kDriftNative };
enum class ForeignWriterPolicy : uint8_t { kFault, kCount };

struct DdsHalConfig {
  WireProfileKind profile = WireProfileKind::kDriftNative;
  DdsParticipantConfig participant;
  std::string command_topic;  // defaults per profile (rt/lowcmd, rt/<controller>/commands, ...)
  std::string state_topic;
  DdsQos command_qos;
  DdsQos state_qos;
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

uint32_t motorSlots(WireProfileKind k);  // 35 (hg), 20 (go), kMaxJoints otherwise
const char* toString(WireProfileKind k);

}  // namespace drift::config
