// The telemetry thread's deadlines, the diagnostics levels and key/values built from shm
// telemetry snapshots, and the log line formats (terminal with an ISO 8601 stamp, journald
// without).
#include <gtest/gtest.h>

#include <cstdlib>
#include <ctime>
#include <regex>
#include <string>

#include "daemon/dds_telemetry_bridge.hpp"
#include "daemon/diagnostics.hpp"
#include "daemon/log_sink.hpp"

namespace drift::daemon {
namespace {

using comms::dds::DiagnosticLevel;

TEST(TelemetryDeadline, StaysOnTheGridAndCountsSkippedPeriods) {
  uint64_t missed = 0;
  // On time: the next grid point is kept as is (no drift by the time a publication took).
  EXPECT_EQ(nextDeadline(1'050, 50, 1'010, &missed), 1'050);
  EXPECT_EQ(missed, 0U);
  // A publication that ended exactly on the next deadline: that point is past, skip to the one
  // after and count one.
  EXPECT_EQ(nextDeadline(1'050, 50, 1'050, &missed), 1'100);
  EXPECT_EQ(missed, 1U);
  // 3.4 periods late: three points skipped, the next one is still on the grid.
  EXPECT_EQ(nextDeadline(1'000, 50, 1'170, &missed), 1'200);
  EXPECT_EQ(missed, 5U);
}

rt::TelemetrySnapshot activeSnapshot() {
  rt::TelemetrySnapshot t;
  t.lifecycle = rt::Lifecycle::kActive;
  t.ticks = 1000;
  t.motor_hz = 1000.0;
  t.adopted = 4;
  t.current_step = 50;
  t.lateness.p99_us = 12.5;
  return t;
}

const comms::dds::DiagnosticStatusData& entry(
    const std::vector<comms::dds::DiagnosticStatusData>& v, const std::string& name) {
  for (const auto& e : v)
    if (e.name == name) return e;
  ADD_FAILURE() << "no entry " << name;
  static const comms::dds::DiagnosticStatusData none;
  return none;
}

std::string value(const comms::dds::DiagnosticStatusData& e, const std::string& key) {
  for (const auto& kv : e.values)
    if (kv.key == key) return kv.value;
  ADD_FAILURE() << e.name << " has no key " << key;
  return "";
}

TEST(DiagnosticsBuilder, ActiveIsOkWithTheCountersAsValues) {
  DiagnosticsBuilder b("arm", "sim");
  const auto v = b.build(activeSnapshot(), 0);
  ASSERT_EQ(v.size(), 3U);
  const auto& ex = entry(v, "driftd: executor");
  EXPECT_EQ(ex.level, DiagnosticLevel::kOk);
  EXPECT_EQ(ex.message, "active");
  EXPECT_EQ(ex.hardware_id, "arm");
  EXPECT_EQ(value(ex, "ticks"), "1000");
  EXPECT_EQ(value(ex, "motor_hz"), "1000.000");
  EXPECT_EQ(value(ex, "lateness_p99_us"), "12.500");
  EXPECT_EQ(value(ex, "chunks_adopted"), "4");
  EXPECT_EQ(value(ex, "measured_delay_steps"), "-1") << "no adoption measured a delay yet";
  EXPECT_EQ(value(ex, "rejected.out_of_limits"), "0");
  const auto& hal = entry(v, "driftd: hal");
  EXPECT_EQ(hal.level, DiagnosticLevel::kOk);
  EXPECT_EQ(value(hal, "hal"), "sim");
  EXPECT_EQ(entry(v, "driftd: chunk writer").level, DiagnosticLevel::kOk);
}

TEST(DiagnosticsBuilder, LevelsFollowTheState) {
  DiagnosticsBuilder b("arm", "dds");
  rt::TelemetrySnapshot t = activeSnapshot();
  int64_t now = 0;
  const int64_t period = 20'000'000;  // 50 Hz telemetry
  b.build(t, now);
  // New overruns and underrun ticks since the previous sample: WARN, with the count.
  t.ticks += 20;
  t.overruns += 2;
  t.underrun_ticks += 5;
  auto v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kWarn);
  EXPECT_EQ(entry(v, "driftd: executor").message, "2 overrun(s) since the last report");
  // Nothing new: back to OK.
  t.ticks += 20;
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kOk);
  // Active but the tick count does not move: stuck once it stood still for kStuckNs (4 samples
  // of 20 ms are not enough, 5 are), not at the first sample that saw no new tick.
  for (int i = 0; i < 4; ++i) {
    v = b.build(t, now += period);
    EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kOk) << i;
  }
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kError);
  EXPECT_EQ(entry(v, "driftd: executor").message, "the executor is not ticking");
  // HAL errors: WARN on the HAL entry only.
  t.ticks += 20;
  t.hal_read_errors = 1;
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: hal").level, DiagnosticLevel::kWarn);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kOk);
  // A latched HAL fault: ERROR on both, naming the fault (and it outranks new overruns).
  t.ticks += 20;
  t.overruns += 1;
  t.lifecycle = rt::Lifecycle::kFault;
  t.fault = rt::FaultCode::kHalStale;
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kError);
  EXPECT_EQ(entry(v, "driftd: executor").message, "fault latched: hal_stale");
  EXPECT_EQ(entry(v, "driftd: hal").level, DiagnosticLevel::kError);
  EXPECT_EQ(value(entry(v, "driftd: executor"), "fault"), "hal_stale");
  // Stopped (inactive after the safe stop): WARN.
  t.lifecycle = rt::Lifecycle::kInactive;
  t.fault = rt::FaultCode::kNone;
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: executor").level, DiagnosticLevel::kWarn);
  EXPECT_EQ(entry(v, "driftd: executor").message, "inactive");
  // A refused publication: WARN on the chunk writer.
  t.publish_rejected[static_cast<size_t>(rt::RejectReason::kNoLease)] = 3;
  v = b.build(t, now += period);
  EXPECT_EQ(entry(v, "driftd: chunk writer").level, DiagnosticLevel::kWarn);
  EXPECT_EQ(value(entry(v, "driftd: chunk writer"), "publish_refused.no_lease"), "3");
}

TEST(DiagnosticsBuilder, EveryEntryKeepsItsKeysAcrossStates) {
  DiagnosticsBuilder b("arm", "can");
  const auto a = b.build(activeSnapshot(), 0);
  rt::TelemetrySnapshot t = activeSnapshot();
  t.lifecycle = rt::Lifecycle::kFault;
  t.fault = rt::FaultCode::kEstop;
  t.writer_heartbeat_age_ns = 5'000'000;
  const auto c = b.build(t, 50'000'000);
  ASSERT_EQ(a.size(), c.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].values.size(), c[i].values.size()) << a[i].name;
    for (size_t k = 0; k < a[i].values.size(); ++k)
      EXPECT_EQ(a[i].values[k].key, c[i].values[k].key);
  }
}

TEST(LogLine, TerminalLinesCarryAnIsoTimestampJournalLinesDoNot) {
  setenv("TZ", "UTC", 1);
  tzset();
  // 2023-11-14T22:13:20.123 UTC
  const int64_t t = 1'700'000'000'123'456'789LL;
  EXPECT_EQ(isoTimestamp(t), "2023-11-14T22:13:20.123+00:00");
  EXPECT_EQ(formatLogLine(false, rt::LogLevel::kWarning, "hal: stale", t),
            "2023-11-14T22:13:20.123+00:00 driftd: warning: hal: stale\n");
  EXPECT_EQ(formatLogLine(false, rt::LogLevel::kInfo, "ready", t),
            "2023-11-14T22:13:20.123+00:00 driftd: ready\n");
  // journald stamps lines itself; it gets the priority prefix only.
  EXPECT_EQ(formatLogLine(true, rt::LogLevel::kWarning, "hal: stale", t), "<4>hal: stale\n");
  setenv("TZ", "CET-1", 1);  // POSIX TZ without a rules database: UTC+1 all year
  tzset();
  EXPECT_EQ(isoTimestamp(t), "2023-11-14T23:13:20.123+01:00");
  setenv("TZ", "UTC+3:30", 1);  // 3:30 west of Greenwich
  tzset();
  EXPECT_EQ(isoTimestamp(t), "2023-11-14T18:43:20.123-03:30");
}

}  // namespace
}  // namespace drift::daemon
