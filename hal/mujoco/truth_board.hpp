#pragma once
// TruthBoard: the MuJoCo scene's ground truth of the latest tick (the cube's pose, the robot's
// joints, contact counters, the success detector), published by the HAL on the RT thread and read
// by the scripted expert, the report and tests, in-process. A word seqlock (base/seqlock.hpp):
// the writer never waits, a reader retries a torn copy a bounded number of times.
//
// Thread contract: writeFromRT() from the executor thread only (the HAL's write()); read() from
// any thread.

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

#include "base/limits.hpp"
#include "base/seqlock.hpp"

namespace drift::hal {

struct SceneTruth {
  uint64_t ticks = 0;     // motor ticks simulated since activate()
  double sim_time = 0.0;  // s, mjData::time
  uint32_t joints = 0;    // robot joints in q
  uint32_t success = 0;   // 1 while the success detector holds (scene.hpp TaskState)
  std::array<double, base::kMaxJoints> q{};
  std::array<double, 3> cube_pos{};
  std::array<double, 4> cube_quat{};  // w x y z
  uint32_t contacts = 0;              // active contacts now
  uint32_t finger_contacts = 0;       // finger-cube contacts now
  uint64_t contact_ticks = 0;         // ticks with at least one finger-cube contact
  uint64_t grasp_ticks = 0;           // ticks with both fingers on the cube and the cube lifted
  uint64_t cube_table_ticks = 0;      // ticks with the cube touching the table (or the floor)
  uint32_t max_contacts = 0;          // most active contacts in one tick
  uint32_t succeeded = 0;             // 1 once the detector held (it may be lost afterwards)
  double first_success_time = -1.0;   // sim time of the first success, -1 if none
  double success_since = -1.0;        // sim time the current success began, -1 while it fails
};
static_assert(std::is_trivially_copyable_v<SceneTruth>);

class TruthBoard {
 public:
  // RT-safe. One writer.
  void writeFromRT(const SceneTruth& t) noexcept {
    // relaxed: only this thread writes gen; the release stores of the words order it.
    const uint64_t g = base::nextOdd(gen_.load(std::memory_order_relaxed));
    gen_.store(g, std::memory_order_relaxed);
    base::storeWords(words_, &t, sizeof t);
    // release: a reader that acquires the even value sees every word of this write.
    gen_.store(g + 1, std::memory_order_release);
  }
  // Any thread. False if nothing was written yet or every attempt was torn.
  bool read(SceneTruth& out, int max_attempts = 64) const noexcept {
    for (int a = 0; a < max_attempts; ++a) {
      // acquire: pairs with the writer's final release store.
      const uint64_t g1 = gen_.load(std::memory_order_acquire);
      if (g1 == 0) return false;
      if ((g1 & 1U) != 0) continue;
      base::loadWords(&out, words_, sizeof out);
      // acquire: a newer write's odd generation is visible once any of its words was read.
      if (gen_.load(std::memory_order_acquire) == g1) return true;
    }
    return false;
  }

 private:
  // gen_: seqlock generation, odd while a write is in progress (see the functions).
  std::atomic<uint64_t> gen_{0};
  std::atomic<uint64_t> words_[base::seqlockWords(sizeof(SceneTruth))]{};
};

}  // namespace drift::hal
