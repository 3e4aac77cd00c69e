#pragma once
// Reading the shm telemetry block: consistent-enough snapshots for driftctl, the status line,
// the JSON report and the delay estimator. Non-RT (allocates).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "rt/shm_segment.hpp"

namespace drift::rt {

struct LatencySummary {
  uint64_t samples = 0;
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
};

// Percentiles of a 1 us-bin histogram: the upper edge of the bin holding the quantile.
LatencySummary summarizeHistogram(const uint64_t* bins, uint32_t n_bins, double max_us);

struct AdoptionEvent {
  uint64_t index = 0, seq = 0;
  int64_t step = 0, obs_step = 0, start_step = 0, delay = 0;
  bool late = false;
  uint32_t prefix_len = 0;
  float seam_pos = -1.0f;  // -1: it replaced no chunk covering that step
  float seam_slope = -1.0f;
};

// Adoptions with index > since (at most kAdoptionLog of the newest), oldest first.
std::vector<AdoptionEvent> readAdoptions(const TelemetryBlock& t, uint64_t since);

// One named HAL counter as read from the telemetry block's HAL counter table.
struct HalCounterValue {
  std::string name;
  uint64_t value = 0;
  uint32_t kind = 0;  // hal::HalCounterKind: 0 count, 1 gauge (signed), 2 recovery
  int64_t signedValue() const { return static_cast<int64_t>(value); }
};

// The HAL counter table (empty until the daemon attached its HAL).
struct HalCounters {
  std::string hal;  // RobotHal::name()
  std::vector<HalCounterValue> counters;
  uint32_t refused = 0;  // counters the HAL listed that found no slot
  uint64_t updates = 0;  // export passes so far
  // Value of the counter `name`, or `missing`.
  uint64_t get(const std::string& name, uint64_t missing = 0) const;
};
HalCounters readHalCounters(const TelemetryBlock& t);

// The delay governor (docs/inference.md), as the worker last stored it.
struct GovernorSnapshot {
  bool configured = false;
  GovernorMode on_excess = GovernorMode::kReleased;  // configured fallback
  GovernorMode mode = GovernorMode::kReleased;       // in force now
  uint32_t max_offset_steps = 0, d_est = 0;
  uint32_t last_trigger = 0;  // kGovernorTrigger* bits
  int64_t last_excess_delay = -1, last_excess_step = -1;
  uint64_t episodes = 0, hold = 0, slow = 0, sync = 0, delay_triggers = 0, expiry_triggers = 0;
};
GovernorSnapshot readGovernor(const TelemetryBlock& t);
// "delay", "prefix_expiry", "delay+prefix_expiry" or "none" for kGovernorTrigger* bits.
const char* governorTriggerName(uint32_t bits);

// The non-zero anomaly and recovery counters (kinds count/recovery) as "name value" pairs,
// the first `max_items` in the HAL's order, then "+N more"; "" when all are zero. For the
// terminal status line and driftctl status.
std::string halAnomalies(const HalCounters& h, size_t max_items);

struct TelemetrySnapshot {
  uint64_t ticks = 0, overruns = 0, max_consecutive_overruns = 0, underruns = 0, underrun_ticks = 0,
           adopted = 0, late_accepted = 0, late_rejected = 0, hal_read_errors = 0,
           hal_write_errors = 0, safety_clamps = 0, nonfinite_blocked = 0, faults = 0, resets = 0,
           published = 0;
  Lifecycle lifecycle = Lifecycle::kUnconfigured;
  FaultCode fault = FaultCode::kNone;
  int64_t current_step = 0;
  uint64_t current_seq = 0, current_epoch = 0;
  int64_t last_delay = -1;
  int64_t last_tick_ns = 0, start_ns = 0;
  double motor_hz = 0, max_tracking_error = 0;
  uint64_t seams_inside_prefix = 0, seams_inside_nonzero = 0, seams_outside_prefix = 0;
  double max_seam_inside_prefix = 0, max_seam_outside_prefix = 0;
  std::array<uint64_t, kRejectReasons> rejected{};
  std::array<uint64_t, kRejectReasons> publish_rejected{};
  std::array<uint64_t, kLatencyBins> lateness_hist{};
  LatencySummary lateness;
  uint64_t writer_pid = 0, lease_count = 0, lease_token = 0;
  int64_t writer_heartbeat_age_ns = -1;  // -1 = never stamped
  int64_t lease_timeout_ns = 0;
  GovernorSnapshot governor;
  HalCounters hal;
};

TelemetrySnapshot snapshotTelemetry(const ShmSegment& seg);

// JSON object with every counter, the lateness summary, the non-empty histogram bins, the
// governor ("governor") and the HAL counters ("hal_counters": {"hal", "refused", "counters":
// {name: value}}, gauges signed).
std::string toJson(const TelemetrySnapshot& s, const std::vector<AdoptionEvent>& adoptions);

}  // namespace drift::rt
