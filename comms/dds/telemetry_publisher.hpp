#pragma once
// TelemetryPublisher: publishes the daemon's view over DDS so that `ros2 topic echo` and ROS 2
// dashboards see it, with no ROS installation:
//   <joint_states_topic>  sensor_msgs/JointState  what the robot does (measured)
//   <commands_topic>      sensor_msgs/JointState  what the robot is told (commanded)
//   <status_topic>        drift::msg::Status      step, chunk seq, epoch, measured delay,
//                                                 latency summaries, fault state
// All reliable, keep-last 10 (the ROS 2 default profile).
//
// Thread contract: create and publish() from one non-RT thread (the daemon's telemetry or
// status thread), never from the RT executor: dds_write may block on a reliable writer.
// publish() takes a plain-data snapshot (TelemetrySample) that the caller fills from the
// executor's shm counters, so this class depends on nothing in rt/.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "comms/dds/participant.hpp"

namespace drift::comms::dds {

inline constexpr uint32_t kTelemetryMaxJoints = 64;

struct TelemetryConfig {
  ParticipantConfig participant;
  std::vector<std::string> joint_names;  // order of the arrays in TelemetrySample
  std::string joint_states_topic = "rt/joint_states";
  std::string commands_topic = "rt/drift/joint_commands";
  std::string status_topic = "rt/drift/status";
  std::string frame_id;  // JointState header.frame_id
};

struct LatencySummaryData {
  uint64_t count = 0;
  int64_t p50_ns = 0;
  int64_t p99_ns = 0;
  int64_t max_ns = 0;
};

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
  uint32_t joints = 0;  // must equal joint_names.size()
  std::array<double, kTelemetryMaxJoints> position{};
  std::array<double, kTelemetryMaxJoints> velocity{};
  std::array<double, kTelemetryMaxJoints> effort{};
  std::array<double, kTelemetryMaxJoints> command_position{};
  std::array<double, kTelemetryMaxJoints> command_velocity{};
  std::array<double, kTelemetryMaxJoints> command_effort{};
};

class TelemetryPublisher {
 public:
  static Result<std::unique_ptr<TelemetryPublisher>> create(const TelemetryConfig& cfg);
  ~TelemetryPublisher();
  TelemetryPublisher(const TelemetryPublisher&) = delete;
  TelemetryPublisher& operator=(const TelemetryPublisher&) = delete;

  // Publishes the three samples. Fails on a joint count mismatch or a DDS write error.
  Result<void> publish(const TelemetrySample& s);
  uint64_t published() const { return published_; }

 private:
  TelemetryPublisher() = default;
  TelemetryConfig cfg_;
  std::unique_ptr<Participant> participant_;
  Entity joint_topic_, command_topic_, status_topic_;
  Entity joint_writer_, command_writer_, status_writer_;
  std::vector<char*> name_ptrs_;  // JointState.name buffer (points into cfg_.joint_names)
  uint64_t published_ = 0;
};

}  // namespace drift::comms::dds
