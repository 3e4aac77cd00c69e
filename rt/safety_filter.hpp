#pragma once
// SafetyFilter: the last gate before the HAL. Per joint: position limits, velocity limit (rate
// limit on the commanded position), optional acceleration limit, velocity/effort feed-forward
// limits. A non-finite value never passes: it is replaced by the previous command and reported
// so that the executor latches a fault.

#include <array>
#include <cstdint>

#include "config/config.hpp"
#include "hal/robot_hal.hpp"

namespace drift::rt {

// Which limit a clamp applied (FilterReport::limits, the recording's `clamp_limits`).
inline constexpr uint32_t kClampPosition = 1U;      // position limits
inline constexpr uint32_t kClampVelocity = 2U;      // the rate limit of the commanded position
inline constexpr uint32_t kClampAcceleration = 4U;  // its acceleration limit
inline constexpr uint32_t kClampFeedForward = 8U;   // velocity / effort feed-forward limits

struct FilterReport {
  uint32_t clamps = 0;     // joint values the filter changed this tick
  uint32_t limits = 0;     // kClamp* bits of the limits that changed them
  bool nonfinite = false;  // a non-finite input was blocked
};

// Thread contract: executor thread only (reset() before the loop starts, or from the RT thread).
class SafetyFilter {
 public:
  SafetyFilter(const config::RobotConfig& robot, double dt);

  // RT-safe. Starts from a standstill at q (activation, reset).
  void reset(const double* q) noexcept;
  // RT-safe. Filters cmd in place (position, velocity, effort feed-forward).
  FilterReport applyFromRT(hal::Command& cmd) noexcept;

  // Non-RT (driftd --replay): continues from a recorded last command and velocity.
  void restore(const std::array<double, hal::kMaxJoints>& pos,
               const std::array<double, hal::kMaxJoints>& vel) noexcept {
    prev_pos_ = pos;
    prev_vel_ = vel;
  }
  const std::array<double, hal::kMaxJoints>& lastPosition() const { return prev_pos_; }
  const std::array<double, hal::kMaxJoints>& lastVelocity() const { return prev_vel_; }

 private:
  struct Limits {
    double pmin, pmax, vmax, amax, emax;
  };
  std::array<Limits, hal::kMaxJoints> lim_{};
  uint32_t n_;
  double dt_;
  std::array<double, hal::kMaxJoints> prev_pos_{};
  std::array<double, hal::kMaxJoints> prev_vel_{};
};

}  // namespace drift::rt
