#pragma once
// ExecutorSnapshot: everything the executor's next tick depends on besides its inputs (the HAL
// state, the queue, the requests), so that a recording started mid-run can be replayed bit for
// bit (docs/recording.md, "Episodes started mid-run"). Taken by the recorder on the RT thread at
// the end of a tick (Executor::snapshotFromRT), restored by driftd --replay into a fresh executor
// before the next tick (Executor::restore). The chunks themselves travel as chunk captures; the
// snapshot names them by their recorded seq and slot.

#include <array>
#include <cstdint>

#include "hal/robot_hal.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

// The chunk reader's state between ticks (rt/chunk_queue.hpp).
struct ReaderSnapshot {
  uint64_t held_seq = 0;  // 0 = no chunk held
  uint32_t held_slot = kNoSlot;
  uint64_t candidate_seq = 0;  // the inspected, not yet adopted chunk; 0 = none
  uint32_t candidate_slot = kNoSlot;
  bool pending = false;
  uint32_t validated_rows = 0;  // of the candidate
  uint32_t bad_bits = 0;        // row verdict so far (non-finite / limits)
  uint32_t rows_per_tick = 1;
  int64_t arrival_k = 0;
  uint64_t late_reported_seq = 0;
  uint64_t seen_latest = 0;  // the queue's `latest` handled (seq << 8 | slot)
};

struct ExecutorSnapshot {
  uint64_t tick = 0;  // taken after this tick
  uint64_t epoch = 0;
  uint8_t mode = 0;        // Executor::Mode
  uint32_t lifecycle = 0;  // telemetry's lifecycle and fault latch
  uint32_t fault = 0;
  double decel_t = 0.0;
  std::array<double, kMaxJoints> decel_v0{};
  std::array<double, kMaxJoints> filter_pos{};  // the safety filter's last command
  std::array<double, kMaxJoints> filter_vel{};
  uint64_t consecutive_missed = 0;
  uint32_t consecutive_write_errors = 0;
  bool hal_was_stale = false;
  bool hal_damp = false;  // the HAL's damp capability
  bool safe_stopped = false;
  uint64_t rejections = 0;  // rate limit of the rejection log lines
  uint64_t rejections_logged = 0;
  hal::RobotState state{};  // as read on that tick
  hal::Command cmd{};       // as written on that tick
  ReaderSnapshot reader{};
};

}  // namespace drift::rt
