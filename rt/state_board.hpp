#pragma once
// StateBoard: the latest robot state, published by the executor every tick, read by anyone
// (inference worker, driftctl, external processes) without ever blocking the executor.
//
// Seqlock: the writer makes `seq` odd, writes every field with relaxed atomic stores, then makes
// `seq` even with release. A reader acquire-loads `seq`, copies, issues an acquire fence and
// re-loads `seq`; an odd or changed value means the copy may be torn and is retried. All fields
// are atomics, so a concurrent copy is never undefined behaviour (and ThreadSanitizer agrees).

#include <cstdint>

#include "hal/robot_hal.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

struct StateSnapshot {
  hal::RobotState state;
  std::array<double, kMaxJoints> command{};
  uint64_t tick = 0;
  int64_t step = 0;
  uint64_t seq = 0;  // even; 0 = never written
};

class StateBoard {
 public:
  explicit StateBoard(StateBlock* block) : b_(block) {}

  // RT-safe. Executor thread only.
  void writeFromRT(const hal::RobotState& s, const double* command, uint64_t tick,
                   int64_t step) noexcept {
    const uint64_t seq = b_->seq.load(std::memory_order_relaxed);
    b_->seq.store(seq + 1, std::memory_order_relaxed);
    // Orders the odd seq before the field stores (seqlock writer).
    std::atomic_thread_fence(std::memory_order_release);
    b_->tick.store(tick, std::memory_order_relaxed);
    b_->step.store(step, std::memory_order_relaxed);
    b_->stamp_ns.store(s.stamp_ns, std::memory_order_relaxed);
    b_->joints.store(s.joints, std::memory_order_relaxed);
    const uint32_t n = s.joints < kMaxJoints ? s.joints : kMaxJoints;
    for (uint32_t i = 0; i < n; ++i) {
      b_->position[i].store(s.position[i], std::memory_order_relaxed);
      b_->velocity[i].store(s.velocity[i], std::memory_order_relaxed);
      b_->effort[i].store(s.effort[i], std::memory_order_relaxed);
      b_->command[i].store(command[i], std::memory_order_relaxed);
    }
    // release: the fields above happen-before a reader that acquires this even seq.
    b_->seq.store(seq + 2, std::memory_order_release);
  }

  // Any thread. Bounded: gives up after `max_attempts` torn copies and returns false.
  bool read(StateSnapshot& out, int max_attempts = 64) const noexcept {
    for (int a = 0; a < max_attempts; ++a) {
      const uint64_t s1 = b_->seq.load(std::memory_order_acquire);
      if ((s1 & 1U) != 0) continue;
      out.tick = b_->tick.load(std::memory_order_relaxed);
      out.step = b_->step.load(std::memory_order_relaxed);
      out.state.stamp_ns = b_->stamp_ns.load(std::memory_order_relaxed);
      uint32_t n = b_->joints.load(std::memory_order_relaxed);
      if (n > kMaxJoints) n = kMaxJoints;
      out.state.joints = n;
      for (uint32_t i = 0; i < n; ++i) {
        out.state.position[i] = b_->position[i].load(std::memory_order_relaxed);
        out.state.velocity[i] = b_->velocity[i].load(std::memory_order_relaxed);
        out.state.effort[i] = b_->effort[i].load(std::memory_order_relaxed);
        out.command[i] = b_->command[i].load(std::memory_order_relaxed);
      }
      // Orders the field loads before the seq re-check (seqlock reader).
      std::atomic_thread_fence(std::memory_order_acquire);
      if (b_->seq.load(std::memory_order_relaxed) == s1) {
        out.seq = s1;
        return s1 != 0;
      }
    }
    return false;
  }

 private:
  StateBlock* b_;
};

}  // namespace drift::rt
