#include "policy/worker/delay_estimator.hpp"

#include <algorithm>
#include <cmath>

namespace drift::policy {

DelayEstimator::DelayEstimator(const DelayEstimatorConfig& c)
    : c_(c), ring_(std::max(1U, c.window)) {}

void DelayEstimator::reset() {
  next_ = 0;
  filled_ = 0;
  total_ = 0;
  warmup_max_ = 0;
  jk_init_ = false;
  srtt_ = rttvar_ = 0.0;
}

void DelayEstimator::addSample(int64_t delay_steps) {
  const auto d = static_cast<uint32_t>(std::clamp<int64_t>(delay_steps, 0, 1 << 20));
  ++total_;
  if (total_ <= c_.warmup) {
    warmup_max_ = std::max(warmup_max_, d);
    return;
  }
  ring_[next_] = d;
  next_ = (next_ + 1) % ring_.size();
  filled_ = std::min(filled_ + 1, ring_.size());
  const double x = d;
  if (!jk_init_) {
    srtt_ = x;
    rttvar_ = x / 2.0;
    jk_init_ = true;
  } else {
    rttvar_ = 0.75 * rttvar_ + 0.25 * std::abs(srtt_ - x);
    srtt_ = 0.875 * srtt_ + 0.125 * x;
  }
}

uint32_t DelayEstimator::estimate() const {
  if (filled_ == 0) {
    // Nothing trustworthy yet: the configured guess, or the warm-up delay if it was larger.
    return std::max(c_.initial_steps, warmup_max_);
  }
  uint32_t est = 0;
  switch (c_.method) {
    case DelayMethod::kMax:
      est = *std::max_element(ring_.begin(), ring_.begin() + static_cast<ptrdiff_t>(filled_));
      break;
    case DelayMethod::kQuantile: {
      std::vector<uint32_t> v(ring_.begin(), ring_.begin() + static_cast<ptrdiff_t>(filled_));
      std::sort(v.begin(), v.end());
      // Nearest-rank quantile.
      const auto rank = static_cast<size_t>(std::ceil(c_.quantile * static_cast<double>(v.size())));
      est = v[std::clamp<size_t>(rank, 1, v.size()) - 1];
      break;
    }
    case DelayMethod::kJacobsonKarels:
      est = static_cast<uint32_t>(std::ceil(srtt_ + c_.jk_k * rttvar_ - 1e-9));
      break;
  }
  if (filled_ < c_.min_samples) est = std::max(est, c_.initial_steps);
  return est;
}

}  // namespace drift::policy
