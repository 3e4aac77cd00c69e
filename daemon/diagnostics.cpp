#include "daemon/diagnostics.hpp"

#include <cstdio>

#include "hal/hal_counters.hpp"

namespace drift::daemon {

using comms::dds::DiagnosticLevel;
using comms::dds::DiagnosticStatusData;

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

void put(DiagnosticStatusData& d, std::string key, std::string value) {
  d.values.push_back({std::move(key), std::move(value)});
}
void put(DiagnosticStatusData& d, std::string key, uint64_t v) {
  put(d, std::move(key), std::to_string(v));
}
void put(DiagnosticStatusData& d, std::string key, int64_t v) {
  put(d, std::move(key), std::to_string(v));
}

// The reasons that exist (the shm arrays have spare slots).
constexpr uint32_t kLastReason = static_cast<uint32_t>(rt::RejectReason::kOutOfLimits);

// Raises the level (never lowers it) and keeps the message of the worst cause.
void raise(DiagnosticStatusData& d, DiagnosticLevel l, const std::string& message) {
  if (static_cast<uint8_t>(l) <= static_cast<uint8_t>(d.level) && !d.message.empty()) return;
  d.level = l;
  d.message = message;
}

}  // namespace

bool isHalFault(rt::FaultCode f) {
  return f == rt::FaultCode::kHalFault || f == rt::FaultCode::kHalStale ||
         f == rt::FaultCode::kHalWrite;
}

std::vector<DiagnosticStatusData> DiagnosticsBuilder::build(const rt::TelemetrySnapshot& t,
                                                            int64_t now_ns) {
  if (!prev_ || t.ticks != prev_->ticks) ticks_moved_ns_ = now_ns;
  const bool stuck = now_ns - ticks_moved_ns_ >= kStuckNs;
  std::vector<DiagnosticStatusData> out{executor(t, stuck), hal(t), writer(t)};
  prev_ = t;
  return out;
}

DiagnosticStatusData DiagnosticsBuilder::executor(const rt::TelemetrySnapshot& t,
                                                  bool stuck) const {
  DiagnosticStatusData d;
  d.name = "driftd: executor";
  d.hardware_id = hardware_id_;
  const rt::TelemetrySnapshot* p = prev_ ? &*prev_ : nullptr;
  if (t.lifecycle == rt::Lifecycle::kFault) {
    raise(d, DiagnosticLevel::kError, std::string("fault latched: ") + rt::toString(t.fault));
  } else if (t.lifecycle != rt::Lifecycle::kActive) {
    raise(d, DiagnosticLevel::kWarn, rt::toString(t.lifecycle));
  } else if (stuck) {
    raise(d, DiagnosticLevel::kError, "the executor is not ticking");
  }
  if (p != nullptr && t.overruns > p->overruns) {
    raise(d, DiagnosticLevel::kWarn,
          std::to_string(t.overruns - p->overruns) + " overrun(s) since the last report");
  }
  if (p != nullptr && t.underrun_ticks > p->underrun_ticks) {
    raise(d, DiagnosticLevel::kWarn, "chunk underrun (no chunk covers the current step)");
  }
  if (d.message.empty()) d.message = rt::toString(t.lifecycle);
  put(d, "lifecycle", rt::toString(t.lifecycle));
  put(d, "fault", rt::toString(t.fault));
  put(d, "faults", t.faults);
  put(d, "resets", t.resets);
  put(d, "ticks", t.ticks);
  put(d, "motor_hz", num(t.motor_hz));
  put(d, "step", t.current_step);
  put(d, "chunk_seq", t.current_seq);
  put(d, "epoch", t.current_epoch);
  put(d, "measured_delay_steps", t.last_delay);
  put(d, "lateness_samples", t.lateness.samples);
  put(d, "lateness_p50_us", num(t.lateness.p50_us));
  put(d, "lateness_p99_us", num(t.lateness.p99_us));
  put(d, "lateness_p999_us", num(t.lateness.p999_us));
  put(d, "lateness_max_us", num(t.lateness.max_us));
  put(d, "overruns", t.overruns);
  put(d, "max_consecutive_overruns", t.max_consecutive_overruns);
  put(d, "underruns", t.underruns);
  put(d, "underrun_ticks", t.underrun_ticks);
  put(d, "chunks_adopted", t.adopted);
  put(d, "late_accepted", t.late_accepted);
  put(d, "late_rejected", t.late_rejected);
  for (uint32_t r = 1; r <= kLastReason; ++r) {
    put(d, std::string("rejected.") + rt::toString(static_cast<rt::RejectReason>(r)),
        t.rejected[r]);
  }
  put(d, "safety_clamps", t.safety_clamps);
  put(d, "nonfinite_blocked", t.nonfinite_blocked);
  put(d, "max_tracking_error_rad", num(t.max_tracking_error));
  return d;
}

DiagnosticStatusData DiagnosticsBuilder::hal(const rt::TelemetrySnapshot& t) const {
  DiagnosticStatusData d;
  d.name = "driftd: hal";
  d.hardware_id = hardware_id_;
  const rt::TelemetrySnapshot* p = prev_ ? &*prev_ : nullptr;
  if (t.lifecycle == rt::Lifecycle::kFault && isHalFault(t.fault)) {
    raise(d, DiagnosticLevel::kError, std::string("fault latched: ") + rt::toString(t.fault));
  }
  if (p != nullptr &&
      (t.hal_read_errors > p->hal_read_errors || t.hal_write_errors > p->hal_write_errors)) {
    raise(d, DiagnosticLevel::kWarn, "HAL errors since the last report");
  }
  // A problem counter of the HAL (bad CRC, ring-full drops, timeouts, ...) that rose since the
  // last report is a warning, named; traffic, gauges and recoveries are not.
  if (p != nullptr) {
    for (const rt::HalCounterValue& c : t.hal.counters) {
      if (c.kind == static_cast<uint32_t>(hal::HalCounterKind::kCount) &&
          c.value > p->hal.get(c.name)) {
        raise(d, DiagnosticLevel::kWarn, c.name + " rose since the last report");
      }
    }
  }
  if (d.message.empty()) d.message = "ok";
  put(d, "hal", hal_name_);
  put(d, "read_errors", t.hal_read_errors);
  put(d, "write_errors", t.hal_write_errors);
  // Every named counter of the HAL from the shm table (hal_counters.hpp), gauges signed.
  for (const rt::HalCounterValue& c : t.hal.counters) {
    if (c.kind == static_cast<uint32_t>(hal::HalCounterKind::kGauge)) {
      put(d, c.name, static_cast<int64_t>(c.value));
    } else {
      put(d, c.name, c.value);
    }
  }
  return d;
}

DiagnosticStatusData DiagnosticsBuilder::writer(const rt::TelemetrySnapshot& t) const {
  DiagnosticStatusData d;
  d.name = "driftd: chunk writer";
  d.hardware_id = hardware_id_;
  const rt::TelemetrySnapshot* p = prev_ ? &*prev_ : nullptr;
  uint64_t refused = 0, refused_before = 0;
  for (uint32_t r = 1; r <= kLastReason; ++r) {
    refused += t.publish_rejected[r];
    if (p != nullptr) refused_before += p->publish_rejected[r];
  }
  if (p != nullptr && refused > refused_before) {
    raise(
        d, DiagnosticLevel::kWarn,
        std::to_string(refused - refused_before) + " publication(s) refused since the last report");
  }
  if (d.message.empty()) d.message = t.writer_pid != 0 ? "lease held" : "no writer";
  put(d, "writer_pid", t.writer_pid);
  put(d, "lease_count", t.lease_count);
  put(d, "heartbeat_age_ms",
      t.writer_heartbeat_age_ns < 0 ? std::string("never")
                                    : num(static_cast<double>(t.writer_heartbeat_age_ns) / 1e6));
  put(d, "lease_timeout_ms", num(static_cast<double>(t.lease_timeout_ns) / 1e6));
  put(d, "published", t.published);
  put(d, "publish_refused", refused);
  for (uint32_t r = 1; r <= kLastReason; ++r) {
    put(d, std::string("publish_refused.") + rt::toString(static_cast<rt::RejectReason>(r)),
        t.publish_rejected[r]);
  }
  return d;
}

}  // namespace drift::daemon
