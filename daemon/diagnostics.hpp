#pragma once
// Diagnostics: driftd's shm telemetry as diagnostic_msgs/DiagnosticStatus entries (what
// `ros2 topic echo /diagnostics` and rqt_robot_monitor show), one entry per part:
//   "driftd: executor"      lifecycle, fault, ticks, lateness, overruns, underruns, delays,
//                           adoptions, rejections, safety clamps
//   "driftd: hal"           the HAL's counters
//   "driftd: chunk writer"  the writer lease, its heartbeat, publications and refusals
// Every entry carries the same keys in every sample (a dashboard's rows do not come and go).
//
// Levels follow the state: a latched fault is ERROR (on the entry of the part that faulted and
// on the executor); not active, or new overruns / underrun ticks / HAL errors / refused
// publications since the previous sample, is WARN; an active executor whose tick count has not
// moved for kStuckNs is ERROR (the RT thread is stuck). Otherwise OK.
//
// Non-RT: called from the telemetry thread with snapshots of the shm block (rt/telemetry.hpp).

#include <optional>
#include <string>
#include <vector>

#include "comms/dds/telemetry_publisher.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

class DiagnosticsBuilder {
 public:
  DiagnosticsBuilder(std::string hardware_id, std::string hal_name)
      : hardware_id_(std::move(hardware_id)), hal_name_(std::move(hal_name)) {}

  // Ticks unchanged this long (CLOCK_MONOTONIC) while active: stuck. Longer than any tick
  // period and than a sample period at the highest rate, so a fast telemetry rate does not
  // see a healthy executor between two ticks as stuck.
  static constexpr int64_t kStuckNs = 100'000'000;

  // The entries for `t` taken at `now_ns` (CLOCK_MONOTONIC); deltas (WARN on new overruns,
  // ...) are against the previous call.
  std::vector<comms::dds::DiagnosticStatusData> build(const rt::TelemetrySnapshot& t,
                                                      int64_t now_ns);

 private:
  comms::dds::DiagnosticStatusData executor(const rt::TelemetrySnapshot& t, bool stuck) const;
  comms::dds::DiagnosticStatusData hal(const rt::TelemetrySnapshot& t) const;
  comms::dds::DiagnosticStatusData writer(const rt::TelemetrySnapshot& t) const;

  std::string hardware_id_;
  std::string hal_name_;
  std::optional<rt::TelemetrySnapshot> prev_;
  int64_t ticks_moved_ns_ = 0;  // when the tick count was last seen changing
};

// True for the fault codes a HAL raises (hal_fault, hal_stale, hal_write).
bool isHalFault(rt::FaultCode f);

}  // namespace drift::daemon
