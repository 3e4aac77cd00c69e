#pragma once
// TruthChannel: the MuJoCo scene's ground truth in a recording (topic /drift/truth,
// docs/recording.md), one message per action step: the truth board's sample that the step's
// first tick read() saw — the cube's pose, the success detector, the robot joints — so that a
// dataset pairs each step's measured joint positions with the cube pose of the same instant
// (the `mujoco` feature source's input, docs/mujoco_features.md).
//
// Exact per step without a lock: the truth board (hal/mujoco/truth_board.hpp) is written by the
// HAL's write() on the RT thread, the same thread that calls onTickFromRT() after it, so the RT
// thread's read of the seqlock is never torn and sees exactly the sample of that tick. After
// every tick the channel keeps a copy of the board (the state the next tick's read() will see);
// on a step's first tick it pushes the copy taken after the previous tick into its own SPSC
// ring, which the recorder's writer thread drains into the episode file. A full ring drops the
// sample and counts it; the RT thread never waits or allocates.
//
// Thread contract: the constructor, addChannel() and drain() from the recorder's writer side
// (under its mutex); onActivate() from the thread activating the executor, before the loop;
// onTickFromRT() from the RT thread only.

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "base/limits.hpp"
#include "base/result.hpp"
#include "base/spsc_ring.hpp"
#include "hal/mujoco/truth_board.hpp"
#include "record/mcap_writer.hpp"

namespace drift::record {

inline constexpr const char* kTopicTruth = "/drift/truth";

// One step's ground truth as recorded.
struct TruthRecord {
  uint64_t episode = 0;
  uint64_t tick = 0;       // the executor tick (the step's first) whose read() saw this sample
  int64_t k = 0;           // its action step
  int64_t wake_ns = 0;     // the tick's wake-up (the message's log time)
  uint64_t sim_ticks = 0;  // SceneTruth::ticks: motor ticks simulated when the sample was taken
  double sim_time = 0.0;
  uint32_t success = 0;
  uint32_t succeeded = 0;
  uint32_t finger_contacts = 0;
  uint32_t joints = 0;
  std::array<double, 3> cube_pos{};
  std::array<double, 4> cube_quat{};  // w x y z
  std::array<double, base::kMaxJoints> q{};
};

class TruthChannel {
 public:
  // Allocates the ring (configure time). `board` outlives the channel (the HAL's).
  TruthChannel(const hal::TruthBoard& board, size_t ring_capacity);

  // Before the loop: the sample the first tick's read() will see.
  void onActivate() noexcept;
  // RT-safe. After every tick, with the episode the recorder records into (0 = none).
  void onTickFromRT(uint64_t episode, uint64_t tick, int64_t k, int64_t wake_ns) noexcept;

  // Writer side: the schema and channel of a new episode file.
  Result<void> addChannel(McapWriter& w);
  // Writer side: writes the queued samples of `episode` (others are discarded); the number of
  // messages written, or the write error.
  Result<uint64_t> drain(McapWriter& w, uint64_t episode);
  // Samples lost to a full ring (relaxed: a statistic).
  uint64_t dropped() const { return dropped_pub_.load(std::memory_order_relaxed); }

 private:
  const hal::TruthBoard& board_;
  base::SpscRing<TruthRecord> ring_;
  // RT-thread state.
  hal::SceneTruth prev_{};  // the board after the previous tick
  bool have_prev_ = false;
  uint64_t last_ep_ = 0;
  int64_t last_k_ = 0;
  TruthRecord rec_{};
  uint64_t dropped_ = 0;
  std::atomic<uint64_t> dropped_pub_{0};  // relaxed: a statistic for the writer side
  // Writer side.
  uint16_t channel_ = 0;
  TruthRecord out_{};
};

std::string truthJson(const TruthRecord& r);

}  // namespace drift::record
