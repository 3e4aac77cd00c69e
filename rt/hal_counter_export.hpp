#pragma once
// HalCounterExport: copies a HAL's named counters (hal/hal_counters.hpp) into the shm
// telemetry block's HAL counter table (docs/queue.md "HAL counters"), where driftctl, the
// report, the status line and the diagnostics read them, and reports the recoveries to log.
//
// Thread contract: one non-RT thread (the daemon's supervisor) calls attach() once after the
// HAL is configured, then update() periodically; it is the table's only writer. The HAL's own
// threads keep updating their counters concurrently (relaxed loads here).

#include <cstdint>
#include <string>
#include <vector>

#include "hal/robot_hal.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

class HalCounterExport {
 public:
  // Minimum time between two log lines of the same recovery counter; rises in between are
  // folded into the next line.
  static constexpr int64_t kRecoveryLogPeriodNs = 1'000'000'000;

  // Writes the names and kinds of every counter `hal` lists (those beyond kHalCounterSlots are
  // counted in `refused`), the HAL's name, then releases the count. Returns the names that were
  // refused (too long, duplicate, no slot left) for a start-up warning.
  std::vector<std::string> attach(TelemetryBlock& t, const hal::RobotHal& hal);

  // A recovery counter that rose: `rises` since its previous log line, now at `value`.
  struct Recovery {
    std::string name;
    uint64_t value = 0;
    uint64_t rises = 0;
  };
  // Stores every current value into its slot; returns the recovery counters to log now (at
  // most one line per counter per kRecoveryLogPeriodNs). Allocates only to return recoveries.
  std::vector<Recovery> update(int64_t now_ns);
  // The line a supervisor logs for a recovery.
  static std::string describe(const std::string& hal, const Recovery& r);

  size_t exported() const { return n_; }

 private:
  struct Pending {
    uint64_t logged_value = 0;  // value at the last line
    int64_t last_log_ns = 0;    // 0 = never logged
  };
  TelemetryBlock* t_ = nullptr;
  hal::HalCounterList list_;
  size_t n_ = 0;  // exported slots
  std::vector<Pending> pending_;
};

}  // namespace drift::rt
