#pragma once
// SimLockstep: the handshake of the exact simulated-step latency
// (`policy.builtin.inject_latency: {mode: sim_steps, steps: d}`, docs/inference.md). An
// evaluation mode for HALs whose time advances per tick (sim, mujoco), refused by the config for
// any other: after the first tick of every action step the RT loop waits until the inference
// worker has acknowledged that step (taken its observation, begun a request or published the
// chunk due at it). So a chunk planned from the observation at step k0 is published while the
// loop stands at k0 + d and adopted at that step, whatever the machine's speed or load.
//
// From the loop's second tick on it waits (driftd starts the worker after the first tick), so the
// first request is planned from the observation at step 0.
//
// Thread contract: waitFromRT() from the RT loop's thread only; arrived()/ack()/release() from
// the worker's thread (release() also from the owner after the worker stopped).

#include <time.h>

#include <atomic>
#include <cstdint>
#include <limits>

namespace drift::rt {

class SimLockstep {
 public:
  static constexpr int64_t kReleased = std::numeric_limits<int64_t>::max();

  // Worker or owner: the loop never waits again (the worker stops; the safe stop needs ticks).
  void release() noexcept {
    // release: pairs with the loop's acquire of acked_.
    acked_.store(kReleased, std::memory_order_release);
  }
  // Worker: the step the loop stands at, waiting (-1: none yet). Everything the loop wrote
  // before it (the StateBoard, telemetry of that tick) is visible after this acquire.
  int64_t arrived() const noexcept { return arrived_.load(std::memory_order_acquire); }
  // Worker: the loop may run on past step k.
  void ack(int64_t k) noexcept {
    // release: what the worker published for step k (the chunk) is visible to the loop's next
    // tick after its acquire of acked_.
    int64_t cur = acked_.load(std::memory_order_relaxed);
    if (cur != kReleased && k > cur) acked_.store(k, std::memory_order_release);
  }

  // RT-safe: no allocation, no lock; sleeps in 20 us slices (simulated robots only). Called
  // before a tick whose predecessor was of step `prev_step`: waits while that step is not
  // acknowledged and `stop` is not set. Returns true if it waited.
  bool waitFromRT(int64_t prev_step, const std::atomic<bool>& stop) noexcept {
    // acquire: pairs with ack()/release().
    if (acked_.load(std::memory_order_acquire) >= prev_step) return false;
    // release: the tick of prev_step (StateBoard, telemetry) happens-before the worker's
    // acquire in arrived().
    arrived_.store(prev_step, std::memory_order_release);
    const timespec slice{0, 20'000};
    // acquire: stop_ of the loop, set with release by its owner.
    while (acked_.load(std::memory_order_acquire) < prev_step &&
           !stop.load(std::memory_order_acquire)) {
      clock_nanosleep(CLOCK_MONOTONIC, 0, &slice, nullptr);
    }
    return true;
  }

 private:
  std::atomic<int64_t> acked_{-1};
  std::atomic<int64_t> arrived_{-1};
};

}  // namespace drift::rt
