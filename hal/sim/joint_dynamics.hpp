#pragma once
// One joint's rigid-body dynamics, shared by SimRobot and the simulated CAN motors/drives so
// that every simulated HAL moves the same way for the same torque:
//   J*qdd = sat(tau) - b*qd - fc*sign(qd), semi-implicit Euler, position limits as hard stops.

#include <algorithm>
#include <cmath>

#include "config/config.hpp"

namespace drift::hal {

struct JointTruth {
  double position = 0.0;
  double velocity = 0.0;
  double effort = 0.0;  // applied (saturated) torque of the last step
};

// RT-safe. Integrates one substep of length h under torque `tau` (saturated to effort_max).
inline void stepJoint(const config::JointConfig& j, const config::SimConfig& sim, double tau,
                      double h, JointTruth& s) noexcept {
  tau = std::clamp(tau, -j.effort_max, j.effort_max);
  const double qd = s.velocity;
  double friction = sim.damping * qd;
  if (sim.coulomb_friction > 0.0 && qd != 0.0) friction += std::copysign(sim.coulomb_friction, qd);
  const double qdd = (tau - friction) / sim.inertia;
  double nqd = qd + h * qdd;
  double nq = s.position + h * nqd;
  if (nq < j.position_min) {
    nq = j.position_min;
    nqd = std::max(0.0, nqd);
  } else if (nq > j.position_max) {
    nq = j.position_max;
    nqd = std::min(0.0, nqd);
  }
  s.position = nq;
  s.velocity = nqd;
  s.effort = tau;
}

}  // namespace drift::hal
