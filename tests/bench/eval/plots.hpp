#pragma once
// PNG plots of the evaluation, drawn with OpenCV (core, imgproc, imgcodecs):
//   seam_position.png / seam_velocity.png  seam per strategy and latency profile (mean, p95)
//   delay_hist.png                         measured adoption delays per latency profile
//   handoff_trajectories.png               executed command around one handoff per strategy
//   horizon_sweep.png                      success, time to goal, hold share, seams against n

#include <string>
#include <vector>

#include "tests/bench/eval/sweeps.hpp"

namespace drift::eval {

// Writes every plot the results allow into `dir`; returns the files written.
std::vector<std::string> writePlots(const EvalResults& r, const std::string& dir);

}  // namespace drift::eval
