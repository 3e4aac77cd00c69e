#pragma once
// TelemetryPublisher: publishes the daemon's view over DDS so that `ros2 topic echo`, rqt and
// ROS 2 dashboards see it, with no ROS installation on the robot PC. Each topic is optional
// (an empty name in the config is not created):
//   joint_states    sensor_msgs/JointState            what the robot does (measured)
//   joint_commands  sensor_msgs/JointState            what the robot is told (commanded)
//   status          drift_msgs/Status                 step, chunk seq, epoch, measured delay,
//                                                     latency summaries, fault state
//   diagnostics     diagnostic_msgs/DiagnosticArray   the same and every counter as key/values
// All reliable, keep-last 10 (the ROS 2 default profile). Type names are ROS 2's DDS names
// (`<pkg>::msg::dds_::<Name>_`); drift_msgs is the package in comms/dds/ros2/drift_msgs.
//
// Thread contract: create and publish from one non-RT thread (the daemon's telemetry thread),
// never from the RT executor: dds_write may block on a reliable writer. publish() takes
// plain-data snapshots that the caller fills from the executor's shm telemetry, so this class
// depends on nothing in rt/.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "comms/dds/participant.hpp"
#include "config/telemetry_dds.hpp"

namespace drift::comms::dds {

inline constexpr uint32_t kTelemetryMaxJoints = 64;

struct TelemetryConfig {
  ParticipantConfig participant;
  std::vector<std::string> joint_names;  // order of the arrays in TelemetrySample
  config::DdsTelemetryTopics topics;     // empty name = not published
  std::string frame_id;                  // header.frame_id
};

struct LatencySummaryData {
  uint64_t count = 0;
  int64_t p50_ns = 0;
  int64_t p99_ns = 0;
  int64_t max_ns = 0;
};

// drift_msgs/Status constants.
enum class FaultState : uint8_t { kRunning = 0, kSafeState = 1, kLatchedFault = 2 };

struct TelemetrySample {
  int64_t stamp_ns = 0;  // CLOCK_REALTIME; 0 = now
  uint64_t step = 0;
  uint64_t chunk_seq = 0;
  uint32_t epoch = 0;
  double measured_delay_steps = 0.0;
  LatencySummaryData tick_jitter;
  LatencySummaryData hal_round_trip;
  uint64_t overruns = 0;
  uint64_t underruns = 0;
  uint64_t hal_stale_events = 0;
  FaultState fault_state = FaultState::kRunning;
  char fault_reason[128] = {};
  bool has_joints = true;  // false: no robot state yet, the JointState topics are skipped
  uint32_t joints = 0;     // must equal joint_names.size() when has_joints
  std::array<double, kTelemetryMaxJoints> position{};
  std::array<double, kTelemetryMaxJoints> velocity{};
  std::array<double, kTelemetryMaxJoints> effort{};
  std::array<double, kTelemetryMaxJoints> command_position{};
  std::array<double, kTelemetryMaxJoints> command_velocity{};
  std::array<double, kTelemetryMaxJoints> command_effort{};
};

// diagnostic_msgs/DiagnosticStatus levels (the .msg's byte constants).
enum class DiagnosticLevel : uint8_t { kOk = 0, kWarn = 1, kError = 2, kStale = 3 };

struct DiagnosticKeyValue {
  std::string key;
  std::string value;
};

struct DiagnosticStatusData {
  DiagnosticLevel level = DiagnosticLevel::kOk;
  std::string name;  // "driftd: executor", ...
  std::string message;
  std::string hardware_id;
  std::vector<DiagnosticKeyValue> values;
};

class TelemetryPublisher {
 public:
  static Result<std::unique_ptr<TelemetryPublisher>> create(const TelemetryConfig& cfg);
  ~TelemetryPublisher();
  TelemetryPublisher(const TelemetryPublisher&) = delete;
  TelemetryPublisher& operator=(const TelemetryPublisher&) = delete;

  // The joint state, joint command and status samples (those configured). Fails on a joint
  // count mismatch or a DDS write error.
  Result<void> publish(const TelemetrySample& s);
  // One DiagnosticArray (when the diagnostics topic is configured). stamp_ns: CLOCK_REALTIME;
  // 0 = now.
  Result<void> publishDiagnostics(const std::vector<DiagnosticStatusData>& statuses,
                                  int64_t stamp_ns = 0);
  bool publishesDiagnostics() const { return diag_writer_.valid(); }
  uint64_t published() const { return published_; }

 private:
  TelemetryPublisher() = default;
  TelemetryConfig cfg_;
  std::unique_ptr<Participant> participant_;
  Entity joint_topic_, command_topic_, status_topic_, diag_topic_;
  Entity joint_writer_, command_writer_, status_writer_, diag_writer_;
  std::vector<char*> name_ptrs_;  // JointState.name buffer (points into cfg_.joint_names)
  uint64_t published_ = 0;
};

}  // namespace drift::comms::dds
