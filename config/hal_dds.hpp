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

// `hal.dds.feedback`: what a plausible state is (docs/safety.md). A state outside these bounds
// latches a fault naming the joint (and refuses activation) before any position command goes out.
struct DdsFeedbackLimits {
  double position_margin = 0.2;  // rad allowed beyond [position_min, position_max]
  double velocity_factor = 3.0;  // |velocity| may reach this * the joint's velocity_limit
  // rad: the first command after activation and after a stale robot returns must lie this close
  // to the measured position; farther ones are withheld (never a step).
  double command_bound = 0.1;
  // s: `driftctl reset` clears a plausibility fault only once every sample of this long a window
  // was plausible (hal.dds.feedback.recovery_ms); otherwise it is refused naming the check.
  double recovery_s = 0.2;
};

// `hal.dds.state_interfaces`: the state interfaces drift uses. A non-finite value in a used one
// drops the sample (and latches a fault); in an unused one it is ignored (ros2_control's
// joint_state_broadcaster fills interfaces a robot does not have with NaN).
struct DdsStateInterfaces {
  bool position = true;  // always used
  bool velocity = true;
  bool effort = false;
  bool operator==(const DdsStateInterfaces&) const = default;
};

// One of Cyclone's own threads, by the name its XML gives it (Threads/Thread[@Name]), created
// SCHED_FIFO `priority` (> 0) by Cyclone itself when the domain is created.
struct DdsCycloneThread {
  std::string name;
  int priority = 0;
  bool operator==(const DdsCycloneThread&) const = default;
};

// The Cyclone 0.10 thread names `hal.dds.threads.cyclone` accepts (Cyclone refuses a domain
// whose XML names any other). The receive threads `recvUC`/`recvMC` are not among them: the
// HAL gives the one that delivers its state `threads.priority` itself.
inline constexpr const char* kCycloneThreadNames[] = {
    "recv", "tev", "dq.builtins", "dq.user", "xmit.user", "lease", "gc", "fsm", "debmon"};

// `hal.dds.threads`: scheduling of the DDS send thread and of the Cyclone receive thread that
// delivers our state samples (docs/dds.md), and of Cyclone's own threads. priority 0 =
// SCHED_OTHER.
struct DdsThreadConfig {
  int priority = 79;      // SCHED_FIFO; default rt.priority - 1 (below the executor)
  std::vector<int> cpus;  // CPU affinity; empty = inherit (rt.nonrt_cpus or all)
  // Cyclone's threads given SCHED_FIFO (priority > 0 only, in kCycloneThreadNames order);
  // default: recv, tev, dq.*, xmit.user, lease at priority - 1, gc at 1 (docs/dds.md).
  std::vector<DdsCycloneThread> cyclone;
};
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
  // true: write() encodes and calls dds_write on the RT thread itself (no send thread, no
  // ring). One thread hand-off less per command, but dds_write allocates, takes Cyclone's
  // locks and runs the sendmsg syscall on the executor (docs/dds.md, BENCHMARKS.md).
  bool write_from_rt = false;
  double max_clock_jump_s = 0.1;  // source-vs-local clock disagreement counted as a jump
  ForeignWriterPolicy foreign_command_writer = ForeignWriterPolicy::kFault;
  DdsFeedbackLimits feedback;
  DdsStateInterfaces interfaces;
  DdsThreadConfig threads;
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
