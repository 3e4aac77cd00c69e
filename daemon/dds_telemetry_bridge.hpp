#pragma once
// DdsTelemetryBridge: with hal.type dds, publishes what the daemon sees over DDS — the robot's
// measured joint states (ROS 2 JointState), what it is told (commanded positions) and
// rt/drift/status (step, chunk seq, epoch, measured delay, lateness summary, fault) — so that
// `ros2 topic echo` and ROS 2 dashboards see driftd. Non-RT: called from the supervisor loop,
// reads the shm telemetry and state board (never the executor's memory).

#include <memory>

#include "comms/dds/telemetry_publisher.hpp"
#include "config/config.hpp"
#include "rt/shm_segment.hpp"

namespace drift::daemon {

class DdsTelemetryBridge {
 public:
  // Null (no error) when hal.type is not dds.
  static Result<std::unique_ptr<DdsTelemetryBridge>> create(const config::Config& cfg);
  // Publishes one sample if `period_ns` has passed since the last one.
  Result<void> maybePublish(const rt::ShmSegment& seg, int64_t now_ns);
  uint64_t published() const { return pub_->published(); }

 private:
  explicit DdsTelemetryBridge(std::unique_ptr<comms::dds::TelemetryPublisher> p, uint32_t joints)
      : pub_(std::move(p)), joints_(joints) {}
  std::unique_ptr<comms::dds::TelemetryPublisher> pub_;
  uint32_t joints_;
  int64_t next_ns_ = 0;
  static constexpr int64_t kPeriodNs = 50'000'000;  // 20 Hz
};

}  // namespace drift::daemon
