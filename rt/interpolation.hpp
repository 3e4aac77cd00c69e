#pragma once
// Interpolation between action rows inside one executor step (r ticks per step).
// Rows are physical positions; u in [0, 1) is the tick's phase within the step.

#include <cstdint>

#include "config/config.hpp"

namespace drift::rt {

// RT-safe. r0 = row for step k (required); r1 = row k+1, rm1 = row k-1, r2 = row k+2 (each may be
// nullptr where the chunk has no such row: the curve then holds / uses one-sided tangents).
// step_hz converts per-step slopes into velocity (units per second).
inline void interpolateRow(config::Interpolation mode, const float* rm1, const float* r0,
                           const float* r1, const float* r2, double u, double step_hz, uint32_t n,
                           double* pos, double* vel) noexcept {
  for (uint32_t j = 0; j < n; ++j) {
    const double p0 = r0[j];
    if (r1 == nullptr || mode == config::Interpolation::kHold) {
      pos[j] = p0;
      vel[j] = 0.0;
      continue;
    }
    const double p1 = r1[j];
    if (mode == config::Interpolation::kLinear) {
      pos[j] = p0 + u * (p1 - p0);
      vel[j] = (p1 - p0) * step_hz;
      continue;
    }
    // Cubic Hermite with Catmull-Rom tangents (one-sided at the chunk ends): C1 across rows.
    const double m0 = rm1 != nullptr ? 0.5 * (p1 - static_cast<double>(rm1[j])) : (p1 - p0);
    const double m1 = r2 != nullptr ? 0.5 * (static_cast<double>(r2[j]) - p0) : (p1 - p0);
    const double u2 = u * u;
    const double u3 = u2 * u;
    pos[j] = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 +
             (u3 - u2) * m1;
    vel[j] = ((6 * u2 - 6 * u) * p0 + (3 * u2 - 4 * u + 1) * m0 + (-6 * u2 + 6 * u) * p1 +
              (3 * u2 - 2 * u) * m1) *
             step_hz;
  }
}

}  // namespace drift::rt
