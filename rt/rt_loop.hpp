#pragma once
// RtLoop: the executor's thread. SCHED_FIFO at the configured priority, CPU affinity, a
// prefaulted stack, and clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) on absolute deadlines.
// A missed deadline is counted and the loop skips to the next future period (no burst of
// catch-up ticks); the executor latches a fault after rt.overrun_limit consecutive misses.
// The period is the motor period divided by rates.sim_speed (driftd --sim-speed): a HAL whose
// time advances per tick (sim, mujoco) then runs faster than real time; `--sim-speed max`
// (rates.simMax()) drops the deadlines: the loop ticks as fast as the machine goes and counts no
// overrun. With a SimLockstep attached (inject_latency sim_steps) the loop waits after the first
// tick of each action step for the worker; such a wait is no overrun either (the deadline
// restarts after it).

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "base/clock.hpp"
#include "base/result.hpp"
#include "config/config.hpp"
#include "rt/executor.hpp"
#include "rt/sim_lockstep.hpp"

namespace drift::rt {

// What this machine offers for RT (reported in one block at start, see describe()).
struct RtEnvironment {
  bool preempt_rt = false;
  std::string kernel;
  int64_t rtprio_soft = 0;   // RLIMIT_RTPRIO
  int64_t memlock_soft = 0;  // RLIMIT_MEMLOCK bytes, -1 = unlimited
  bool root = false;
  std::string isolated_cpus;  // /sys/devices/system/cpu/isolated
  std::string governor;       // cpu0 scaling governor, if readable
  int online_cpus = 0;
  std::string describe() const;
};
RtEnvironment probeRtEnvironment();

// The CPUs for driftd's non-RT threads: rt.nonrt_cpus if given; else, with rt.cpus given, the
// `online` CPUs not in rt.cpus (none left: empty); else empty (no pinning).
std::vector<int> nonRtCpus(const config::RtConfig& rt, const std::vector<int>& online);

// Locks current and future pages (process-wide). Returns an error naming what is missing.
Result<void> lockMemory();

struct RtLoopReport {
  bool fifo = false;      // SCHED_FIFO was granted
  bool affinity = false;  // pinned as configured (or no pinning asked)
  bool memory_locked = false;
  std::vector<std::string> warnings;
};

class RtLoop {
 public:
  RtLoop(Executor& exec, const config::RtConfig& rt, const config::RatesConfig& rates);
  ~RtLoop();
  RtLoop(const RtLoop&) = delete;
  RtLoop& operator=(const RtLoop&) = delete;

  // Starts the thread and waits until it has applied its RT settings. With rt.enforce, a
  // missing capability is an error (the thread is not left running).
  Result<RtLoopReport> start(bool memory_locked);
  // Asks the executor for a safe stop, waits until it holds still (or `timeout_s`), then ends
  // the thread. Returns true if the safe state was reached before the timeout.
  bool stop(double timeout_s);
  // Ends the thread at once (tests; the executor keeps its last command).
  void abort();
  bool running() const { return running_.load(std::memory_order_acquire); }
  // Before start(): the lock-step handshake of inject_latency sim_steps (owned by the caller,
  // outlives the loop).
  void attachLockstep(SimLockstep* l) { lockstep_ = l; }
  // Before start(), simulated robots (driftd --sim-duration): at this tick the loop itself asks
  // the executor for the safe stop, so the episode ends at an exact simulated time whatever the
  // supervisor's wake-up; 0 = never.
  void setSimStopTick(uint64_t tick) { sim_stop_tick_ = tick; }
  bool simStopReached() const { return sim_stop_reached_.load(std::memory_order_acquire); }
  // Tests only: freezes the loop (no ticks) to simulate a hung executor.
  void setHangForTest(bool h) { hang_.store(h, std::memory_order_relaxed); }

 private:
  void run();

  Executor& exec_;
  config::RtConfig rt_;
  int64_t period_ns_;
  bool max_speed_;  // --sim-speed max: no deadlines
  uint32_t ticks_per_step_;
  SimLockstep* lockstep_ = nullptr;
  uint64_t sim_stop_tick_ = 0;
  // sim_stop_reached_: release by the loop at the stop tick, acquire by simStopReached().
  std::atomic<bool> sim_stop_reached_{false};
  std::thread thread_;
  // stop_: release-stored by stop()/abort(), acquire-loaded by the loop once per tick.
  std::atomic<bool> stop_{false};
  // running_: release by the loop after setup, acquire by start()/running().
  std::atomic<bool> running_{false};
  // hang_: relaxed flag for the hung-executor test.
  std::atomic<bool> hang_{false};
  // setup_done_: release by the loop when setup_ is written; acquire by start().
  std::atomic<bool> setup_done_{false};
  RtLoopReport setup_;
  std::string setup_error_;
};

}  // namespace drift::rt
