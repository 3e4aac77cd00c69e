#pragma once
// ExecutorObserver: the one hook through which the executor shows what it did, tick by tick, to
// a recorder (record/recorder.hpp) without knowing it. The executor calls it at the end of every
// tick with a view of its inputs (HAL state and status, what the chunk reader saw, the requests
// it took) and its output (the command written). An observer must not block the RT thread.
//
// Thread contract: onActivate() from the thread that activates the executor (non-RT, before the
// loop); onTickFromRT()/onTimingFromRT() from the RT thread only.

#include <cstdint>

#include "hal/robot_hal.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

class Executor;

struct TickView {
  uint64_t tick = 0;
  int64_t k = 0;  // action step
  int64_t deadline_ns = 0;
  int64_t wake_ns = 0;
  hal::HalStatus read_status = hal::HalStatus::kOk;
  hal::HalStatus write_status = hal::HalStatus::kOk;
  const hal::RobotState* state = nullptr;  // as read this tick
  const hal::Command* cmd = nullptr;       // as written this tick (after the safety filter)
  const PollResult* poll = nullptr;        // the chunk reader's verdict this tick
  const ChunkView* current = nullptr;      // the chunk held after this tick
  uint64_t seen_latest = 0;                // the queue's `latest` the reader has handled
  uint64_t epoch = 0;                      // the epoch this tick ran under
  Lifecycle lifecycle = Lifecycle::kInactive;
  FaultCode fault = FaultCode::kNone;
  // Requests taken at the start of this tick (a replay re-issues them before the same tick).
  bool took_estop = false;
  bool took_reset = false;
  bool saw_safe_stop = false;
  uint32_t clamps = 0;        // safety filter clamps this tick
  uint32_t clamp_limits = 0;  // which limits (rt/safety_filter.hpp kClamp* bits)
  // The executor itself, for Executor::snapshotFromRT (an episode that starts mid-run).
  const Executor* executor = nullptr;
};

class ExecutorObserver {
 public:
  virtual ~ExecutorObserver() = default;
  ExecutorObserver() = default;
  ExecutorObserver(const ExecutorObserver&) = delete;
  ExecutorObserver& operator=(const ExecutorObserver&) = delete;
  // Non-RT: the state the executor starts holding, the hold command and the epoch.
  virtual void onActivate(const hal::RobotState& state, const hal::Command& hold,
                          uint64_t epoch) = 0;
  // RT-safe. After every tick.
  virtual void onTickFromRT(const TickView& v) noexcept = 0;
  // RT-safe. After the tick `tick`, with the periods the loop missed after it (0 = on time).
  virtual void onTimingFromRT(uint64_t tick, uint64_t missed) noexcept = 0;
};

}  // namespace drift::rt
