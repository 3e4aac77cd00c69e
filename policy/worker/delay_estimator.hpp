#pragma once
// DelayEstimator: the execution offset d_est (in action steps) for the next request, learned
// from the delays the executor measured at adoption (k_adopt - obs_step, consumed-index delta,
// never wall clock).
//
// Methods: `max` of the last N samples, a high `quantile` of them, or Jacobson-Karels
// (srtt + k * rttvar, as TCP's retransmission timer). Cold start: until `min_samples` samples
// are in the window the estimate is at least `initial_steps` (never under-estimate), and the
// first `warmup` samples (first calls are slow: caches, page faults, JIT of the BLAS) are not
// put into the window, so one warm-up outlier cannot poison the estimate.
//
// Thread contract: one thread (the inference worker).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "config/policy_builtin.hpp"

namespace drift::policy {

using config::DelayEstimatorConfig;
using config::DelayMethod;

class DelayEstimator {
 public:
  explicit DelayEstimator(const DelayEstimatorConfig& c);
  void addSample(int64_t delay_steps);
  // The execution offset to condition the next request on.
  uint32_t estimate() const;
  uint64_t samples() const { return total_; }
  void reset();

 private:
  DelayEstimatorConfig c_;
  std::vector<uint32_t> ring_;
  size_t next_ = 0;
  size_t filled_ = 0;
  uint64_t total_ = 0;
  uint32_t warmup_max_ = 0;
  double srtt_ = 0.0;
  double rttvar_ = 0.0;
  bool jk_init_ = false;
};

}  // namespace drift::policy
