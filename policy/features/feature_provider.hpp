#pragma once
// FeatureProvider: what the inference worker asks for features before it starts a request.
// A provider either hands out the newest usable features with their observation's identity,
// or says why none may be used now; the worker then starts no request (no chunk from a stale
// observation) and counts the reason (docs/vision.md).
//
// Thread contract: acquire() from the inference thread only.

#include <atomic>
#include <cstdint>

#include "policy/features/feature_view.hpp"

namespace drift::policy {

enum class FeatureGate : uint8_t {
  kOk = 0,
  kNoFeatures,     // nothing written yet (backbone not started, cameras still opening)
  kStaleFrames,    // a camera's newest frame is older than its max_staleness_s
  kStaleFeatures,  // the features come from an observation older than max_observation_age_s
  kRejected,       // the board held malformed features (another process's bug): ignored
};

const char* toString(FeatureGate g);

// Why requests were not started, and how many were (relaxed: read by the report).
struct FeatureGateStats {
  std::atomic<uint64_t> ok{0};
  std::atomic<uint64_t> no_features{0};
  std::atomic<uint64_t> stale_frames{0};
  std::atomic<uint64_t> stale_features{0};
  std::atomic<uint64_t> rejected{0};
  void count(FeatureGate g) {
    constexpr auto r = std::memory_order_relaxed;
    switch (g) {
      case FeatureGate::kOk:
        ok.fetch_add(1, r);
        break;
      case FeatureGate::kNoFeatures:
        no_features.fetch_add(1, r);
        break;
      case FeatureGate::kStaleFrames:
        stale_frames.fetch_add(1, r);
        break;
      case FeatureGate::kStaleFeatures:
        stale_features.fetch_add(1, r);
        break;
      case FeatureGate::kRejected:
        rejected.fetch_add(1, r);
        break;
    }
  }
};

class FeatureProvider {
 public:
  virtual ~FeatureProvider() = default;
  // The newest features, valid until the next acquire(); `now_ns` is CLOCK_MONOTONIC.
  virtual FeatureGate acquire(int64_t now_ns, FeatureView& out) = 0;
};

}  // namespace drift::policy
