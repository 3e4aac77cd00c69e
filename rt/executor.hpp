#pragma once
// Executor: the hard-RT control period. Every tick: HAL read -> pick the row for step k (adopt a
// newer chunk when it covers k) -> interpolate -> safety filter -> HAL write -> publish state and
// telemetry. Faults latch a safe state until reset.
//
// This class is the tick logic only (deterministic, testable tick by tick with the simulated
// robot); RtLoop (rt_loop.hpp) owns the thread, the clock and overrun handling.
//
// Thread contract: configure()/activate() from the owner thread before the loop runs;
// tickFromRT()/noteTimingFromRT() from the RT thread only; request*() and the getters from any
// thread.

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "hal/robot_hal.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/executor_observer.hpp"
#include "rt/executor_snapshot.hpp"
#include "rt/log_ring.hpp"
#include "rt/safety_filter.hpp"
#include "rt/shm_segment.hpp"
#include "rt/state_board.hpp"

namespace drift::rt {

class Executor {
 public:
  // Copies the values it needs from `cfg`: a later config reload cannot change them under the
  // running loop (those keys need a restart, daemon/config_reload.cpp).
  Executor(const config::Config& cfg, hal::RobotHal& hal, ShmSegment& seg);
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  // Non-RT. Reads the first state from the (already active) HAL and starts holding it.
  Result<void> activate();

  // RT-safe. One control period. deadline_ns = the scheduled wake-up, wake_ns = actual.
  void tickFromRT(uint64_t tick, int64_t deadline_ns, int64_t wake_ns) noexcept;
  // RT-safe. Called after each tick by the loop: `missed` periods were skipped (0 = on time).
  void noteTimingFromRT(uint64_t missed) noexcept;

  // Any thread. Latch the safe state (e-stop) / clear a latched fault. Both bump the epoch so
  // that chunks planned before them are never executed.
  void requestEstop() noexcept;
  void requestReset() noexcept;
  // Any thread. Decelerate to a standstill and hold (shutdown); safeStopped() once reached.
  void requestSafeStop() noexcept { safe_stop_req_.store(true, std::memory_order_release); }
  bool safeStopped() const noexcept { return safe_stopped_.load(std::memory_order_acquire); }

  // Non-RT, before the loop starts. Fault latches, resets, underrun starts, late and refused
  // chunks (rate-limited) and the safe stop are then written to `ring` as fixed-size records (never
  // formatted here).
  void attachLog(LogRing* ring) noexcept { log_ = ring; }
  // Non-RT, before activate(): `o` sees every tick (rt/executor_observer.hpp); null = none.
  void attachObserver(ExecutorObserver* o) noexcept { observer_ = o; }

  Lifecycle lifecycle() const noexcept;
  FaultCode fault() const noexcept;
  const hal::Command& lastCommand() const { return cmd_; }  // RT thread / loop stopped only

  // RT-safe (the RT thread, between ticks: an observer's onTickFromRT). The state the next tick
  // depends on besides its inputs (rt/executor_snapshot.hpp).
  void snapshotFromRT(ExecutorSnapshot& out) const noexcept;
  // Non-RT, after activate() and before the first tick (driftd --replay): continues from `s`,
  // with the chunks it names republished into slots `held_slot` / `candidate_slot`.
  Result<void> restore(const ExecutorSnapshot& s, uint32_t held_slot, uint32_t candidate_slot);

 private:
  enum class Mode : uint8_t { kWaiting, kTracking, kUnderrun, kFault, kStopping };
  void latchFault(FaultCode code) noexcept;
  void handleRequests() noexcept;
  void pollQueue(int64_t k, uint64_t epoch) noexcept;
  bool trackRow(int64_t k, double u) noexcept;
  void decelerate(bool damp) noexcept;
  void hold() noexcept;
  void enterStop(Mode m) noexcept;
  void publish(uint64_t tick, int64_t k) noexcept;
  void notifyObserver(int64_t deadline_ns, uint64_t epoch) noexcept;
  void logFromRT(LogLevel level, LogEvent ev, int64_t a, int64_t b, int64_t c) noexcept;

  const config::ExecutorConfig exec_cfg_;
  const std::vector<std::string> joint_names_;  // for setup messages only
  const double motor_hz_;
  std::array<double, kMaxJoints> kp_{};  // per joint, from robot.joints[*].kp
  std::array<double, kMaxJoints> kd_{};
  hal::RobotHal& hal_;
  ShmSegment& seg_;
  TelemetryBlock* tel_;
  ChunkReader reader_;
  StateBoard board_;
  SafetyFilter filter_;
  uint32_t n_;
  uint32_t r_;
  double dt_;
  double step_hz_;
  bool hal_damp_;

  // RT-thread state.
  hal::RobotState state_{};
  hal::Command cmd_{};
  std::array<float, kMaxJoints * 4> rows_{};  // rows k-1, k, k+1, k+2 (D <= kMaxJoints)
  std::array<double, kMaxJoints> pos_{};
  std::array<double, kMaxJoints> vel_{};
  std::array<double, kMaxJoints> decel_v0_{};
  Mode mode_ = Mode::kWaiting;
  double decel_t_ = 0.0;
  bool damp_now_ = false;
  uint64_t consecutive_missed_ = 0;
  uint32_t consecutive_write_errors_ = 0;
  bool hal_was_stale_ = false;            // the HAL reported kStale and no fresh state since
  uint64_t rejections_ = 0;               // chunks refused at adoption (late ones apart)
  uint64_t rejections_logged_ = 0;        // value of rejections_ at the last log line
  LogRing* log_ = nullptr;                // optional; set before the loop starts
  ExecutorObserver* observer_ = nullptr;  // optional; set before activate()
  // This tick's inputs as the observer sees them (TickView).
  PollResult poll_{};
  hal::HalStatus read_status_ = hal::HalStatus::kOk;
  hal::HalStatus write_status_ = hal::HalStatus::kOk;
  bool took_estop_ = false;
  bool took_reset_ = false;
  bool saw_safe_stop_ = false;
  uint32_t clamps_ = 0;
  uint32_t clamp_limits_ = 0;
  uint64_t tick_ = 0;    // tick being executed (for log records)
  int64_t wake_ns_ = 0;  // its wake-up time
  int64_t k_ = 0;        // its action step

  // Requests from other threads: exchange()d (acq_rel) by the RT thread once per tick.
  std::atomic<bool> estop_req_{false};
  std::atomic<bool> reset_req_{false};
  std::atomic<bool> safe_stop_req_{false};
  // Set (release) by the RT thread once a safe stop reached a standstill.
  std::atomic<bool> safe_stopped_{false};
};

}  // namespace drift::rt
