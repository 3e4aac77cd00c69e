#include "rt/safety_filter.hpp"

#include <algorithm>
#include <cmath>

namespace drift::rt {

SafetyFilter::SafetyFilter(const config::RobotConfig& robot, double dt)
    : n_(static_cast<uint32_t>(std::min<size_t>(robot.joints.size(), hal::kMaxJoints))), dt_(dt) {
  for (uint32_t i = 0; i < n_; ++i) {
    const auto& j = robot.joints[i];
    lim_[i] = {j.position_min, j.position_max, j.velocity_max, j.acceleration_max, j.effort_max};
  }
}

void SafetyFilter::reset(const double* q) noexcept {
  for (uint32_t i = 0; i < n_; ++i) {
    prev_pos_[i] = std::clamp(q[i], lim_[i].pmin, lim_[i].pmax);
    prev_vel_[i] = 0.0;
  }
}

FilterReport SafetyFilter::applyFromRT(hal::Command& cmd) noexcept {
  FilterReport rep;
  auto clampCount = [&rep](double v, double lo, double hi, uint32_t limit) {
    const double c = std::clamp(v, lo, hi);
    if (c != v) {
      ++rep.clamps;
      rep.limits |= limit;
    }
    return c;
  };
  for (uint32_t i = 0; i < n_; ++i) {
    const Limits& l = lim_[i];
    double p = cmd.position[i];
    if (!std::isfinite(p)) {
      rep.nonfinite = true;
      p = prev_pos_[i];
    }
    p = clampCount(p, l.pmin, l.pmax, kClampPosition);
    // Rate limit: the commanded position moves at most vmax * dt per tick.
    double v = (p - prev_pos_[i]) / dt_;
    v = clampCount(v, -l.vmax, l.vmax, kClampVelocity);
    if (l.amax > 0.0) {
      // Plan the stop: relative to the target's own velocity, approach no faster than the
      // speed from which amax can still brake within the remaining distance. Without this the
      // acceleration cap alone overshoots every jump of the target and rings around it.
      const double e = p - prev_pos_[i];
      const double v_ref =
          std::isfinite(cmd.velocity[i]) ? std::clamp(cmd.velocity[i], -l.vmax, l.vmax) : 0.0;
      const double v_stop = std::sqrt(2.0 * l.amax * std::abs(e));
      if (e > 0.0) {
        v = std::min(v, v_ref + v_stop);
      } else if (e < 0.0) {
        v = std::max(v, v_ref - v_stop);
      }
      v = clampCount(v, prev_vel_[i] - l.amax * dt_, prev_vel_[i] + l.amax * dt_,
                     kClampAcceleration);
    }
    p = std::clamp(prev_pos_[i] + v * dt_, l.pmin, l.pmax);
    double vff = cmd.velocity[i];
    if (!std::isfinite(vff)) {
      rep.nonfinite = true;
      vff = 0.0;
    }
    double eff = cmd.effort[i];
    if (!std::isfinite(eff)) {
      rep.nonfinite = true;
      eff = 0.0;
    }
    if (!std::isfinite(cmd.kp[i]) || !std::isfinite(cmd.kd[i]) || cmd.kp[i] < 0.0 ||
        cmd.kd[i] < 0.0) {
      rep.nonfinite = true;
      cmd.kp[i] = 0.0;
      cmd.kd[i] = 0.0;
    }
    cmd.position[i] = p;
    cmd.velocity[i] = clampCount(vff, -l.vmax, l.vmax, kClampFeedForward);
    cmd.effort[i] = clampCount(eff, -l.emax, l.emax, kClampFeedForward);
    prev_pos_[i] = p;
    prev_vel_[i] = v;
  }
  return rep;
}

}  // namespace drift::rt
