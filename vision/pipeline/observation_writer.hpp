#pragma once
// ObservationWriter: the cameras' frame sink. Pairs each captured frame with the robot state
// the executor published last (shm StateBoard: measured positions, action step, stamp) and
// commits both to the camera's slot of the observation board (docs/vision.md, "Timestamps").
//
// Thread contract: onFrame() is called by each camera's capture thread, each writing only its
// own camera's slot (the board allows one writer per camera).

#include <array>
#include <atomic>

#include "rt/state_board.hpp"
#include "vision/boards/observation_board.hpp"
#include "vision/sensors/camera.hpp"

namespace drift::vision {

class ObservationWriter final : public FrameSink {
 public:
  ObservationWriter(ObservationBoard& board, rt::StateBlock* state, uint32_t joints)
      : board_(board), state_(state), joints_(joints) {}
  // Samples the robot state at the capture instant (before preprocessing).
  void onGrabbed(uint32_t camera, int64_t capture_ns) override;
  void onFrame(const CapturedFrame& frame) override;

  // Frames dropped because the executor had not published a state yet (relaxed counters).
  uint64_t framesWithoutState() const { return no_state_.load(std::memory_order_relaxed); }
  uint64_t framesRejected() const { return rejected_.load(std::memory_order_relaxed); }
  // |capture_ns - state_ns| of the last frame of camera c: the pairing error (ns).
  int64_t lastPairingErrorNs(uint32_t c) const {
    return c < pair_err_.size() ? pair_err_[c].load(std::memory_order_relaxed) : 0;
  }

 private:
  ObservationBoard& board_;
  rt::StateBoard state_;
  uint32_t joints_;
  std::atomic<uint64_t> no_state_{0};
  std::atomic<uint64_t> rejected_{0};
  std::array<std::atomic<int64_t>, kMaxCameras> pair_err_{};
  // The state sampled by onGrabbed, per camera (each touched only by its capture thread).
  struct Sample {
    bool ok = false;
    rt::StateSnapshot snap;
  };
  std::array<Sample, kMaxCameras> at_grab_{};
};

}  // namespace drift::vision
