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
};

TelemetrySnapshot snapshotTelemetry(const ShmSegment& seg);

// JSON object with every counter, the lateness summary and the non-empty histogram bins.
std::string toJson(const TelemetrySnapshot& s, const std::vector<AdoptionEvent>& adoptions);

}  // namespace drift::rt
