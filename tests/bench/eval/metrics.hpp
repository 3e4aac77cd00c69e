#pragma once
// Metrics of the evaluation, computed from an episode's executed command trace:
//
//  * the executed step trace e[k]: the row the executor ran at step k (the chunk that held
//    step k at its first tick, read from the captured chunk), or, while no chunk covered k, the
//    command it sent (hold / decelerate). Under the executor's interpolation e[k] is the
//    command at the step's first tick, before the safety filter (whose clamps are counted).
//  * seam at an adoption at step a, against the chunk it replaced (old): dpos = max_j
//    |e[a] - old(a)|; dvel = max_j |(e[a+1] - e[a]) - (old(a+1) - old(a))| * action_hz. If no
//    chunk covered a (the robot was holding), old is the per-tick command extrapolated from
//    the last two ticks.
//  * jerk: third difference of e[k] * action_hz^3; the seam's is the max over the stencils
//    that straddle a, the interior's the max over the stencils inside the new chunk's
//    executed segment (up to the next adoption or the next hold).
//
// Aggregates leave out each episode's first adoption (a start from rest, not a handoff).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "rt/telemetry.hpp"
#include "tests/bench/eval/episode.hpp"

namespace drift::eval {

// Interior jerk below this (rad/s^3: float32 rounding of the rows alone gives ~0.1) means the
// chunk barely moves; such adoptions are left out of the jerk ratio.
inline constexpr double kJerkFloor = 1.0;

std::vector<AdoptionSeam> computeSeams(const EpisodeResult& ep,
                                       const std::vector<rt::AdoptionEvent>& events);
// Seconds without a chunk executing, from the first adoption on.
double holdSeconds(const EpisodeResult& ep);

struct Dist {
  size_t n = 0;
  double mean = 0.0, p50 = 0.0, p95 = 0.0, max = 0.0;
};
Dist summarize(std::vector<double> v);

struct CellStats {
  uint32_t episodes = 0;
  uint64_t handoffs = 0;             // adoptions, first of each episode left out
  uint64_t inside_prefix = 0;        // ... adopted inside the committed prefix
  uint64_t inside_nonzero_pos = 0;   // ... with dpos != 0 (must be 0: bit-identical rows)
  uint64_t slope_in_prefix = 0;      // ... with a + 1 inside the prefix too
  uint64_t slope_nonzero = 0;        // ... and dvel != 0 (must be 0)
  uint64_t exec_inside_nonzero = 0;  // the executor's own row seam != 0 where committed
  double max_inside_dpos = 0.0;
  Dist dpos, dvel, seam_jerk, jerk_ratio, delay;
  std::map<int64_t, uint64_t> delay_hist;
  double tracking_rms = 0.0;  // mean over episodes
  double tracking_max = 0.0;  // max over episodes
  uint64_t underruns = 0, late = 0, safety_clamps = 0, faults = 0, prefix_short = 0;
  uint64_t prefix_mismatch = 0, publish_rejected = 0, requests = 0;
  double goals_mean = 0.0;  // goals reached per episode
  uint32_t goals_target = 0;
  double success = 0.0;        // fraction of episodes reaching every goal
  double time_to_goal = -1.0;  // mean over reached goals, s; -1 = none reached
  double hold_s = 0.0;         // mean per episode, s
  double hold_frac = 0.0;      // hold time / episode time
  double duration_s = 0.0;     // mean episode length, s
  std::vector<std::string> errors;
};

CellStats aggregate(const std::vector<EpisodeResult>& episodes);

}  // namespace drift::eval
