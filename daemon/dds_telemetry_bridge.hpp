#pragma once
// DdsTelemetryBridge: with a `telemetry.dds` section (any HAL: sim, CAN, DDS), publishes what
// the daemon sees over DDS — the measured and commanded joint states (sensor_msgs/JointState),
// rt/drift/status (drift_msgs/Status) and rt/diagnostics (diagnostic_msgs/DiagnosticArray,
// daemon/diagnostics.hpp) — on its own participant, each topic as configured.
//
// Its own thread publishes once per telemetry.dds period on absolute CLOCK_MONOTONIC deadlines
// (the period does not stretch by the time a publication takes); a period missed entirely is
// skipped and counted, never published late in a burst. It reads only the shm telemetry block
// and the StateBoard (never the executor's memory), like driftctl.
//
// Thread contract: create/start/stop from the supervisor thread; the telemetry thread is
// non-RT (it inherits the daemon's non-RT CPUs and blocked supervisor signals).

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "comms/dds/telemetry_publisher.hpp"
#include "config/config.hpp"
#include "daemon/diagnostics.hpp"
#include "daemon/log_sink.hpp"
#include "rt/shm_segment.hpp"

namespace drift::daemon {

// The first deadline after `now` on the grid next + k * period (k >= 0); adds the number of
// grid points skipped (deadlines already past) to *missed. `period_ns` > 0.
int64_t nextDeadline(int64_t next_ns, int64_t period_ns, int64_t now_ns, uint64_t* missed);

struct TelemetryThreadStats {
  uint64_t published = 0;  // periods in which every configured topic was written
  uint64_t missed = 0;     // periods skipped because the previous publication overran them
  uint64_t errors = 0;     // publications that failed (first one logged)
};

class DdsTelemetryBridge {
 public:
  // Null (no error) without a telemetry.dds section.
  static Result<std::unique_ptr<DdsTelemetryBridge>> create(const config::Config& cfg,
                                                            const std::string& hal_name,
                                                            LogSink& log);
  ~DdsTelemetryBridge();
  DdsTelemetryBridge(const DdsTelemetryBridge&) = delete;
  DdsTelemetryBridge& operator=(const DdsTelemetryBridge&) = delete;

  // Starts the telemetry thread on `seg` (which must outlive stop()).
  void start(const rt::ShmSegment& seg);
  // Publishes a last sample (the state the daemon stopped in), joins the thread. Idempotent.
  void stop();
  // One publication of every configured topic from the shm state now.
  Result<void> publishOnce(const rt::ShmSegment& seg);
  TelemetryThreadStats stats() const;

 private:
  DdsTelemetryBridge(std::unique_ptr<comms::dds::TelemetryPublisher> p, const config::Config& cfg,
                     const std::string& hal_name, LogSink& log);
  void run();

  std::unique_ptr<comms::dds::TelemetryPublisher> pub_;
  DiagnosticsBuilder diag_;
  LogSink& log_;
  uint32_t joints_;
  int64_t period_ns_;
  bool wants_joints_;
  const rt::ShmSegment* seg_ = nullptr;
  std::thread thread_;
  mutable std::mutex mu_;  // guards stop_ and stats_
  std::condition_variable cv_;
  bool stop_ = false;
  TelemetryThreadStats stats_;
};

}  // namespace drift::daemon
