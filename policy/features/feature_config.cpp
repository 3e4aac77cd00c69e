// policy.features itself is parsed by config/features.cpp; what stays here is the runtime's
// wording of the feature gate (feature_provider.hpp).
#include "policy/features/feature_provider.hpp"

namespace drift::policy {

const char* toString(FeatureGate g) {
  switch (g) {
    case FeatureGate::kOk:
      return "ok";
    case FeatureGate::kNoFeatures:
      return "no features yet";
    case FeatureGate::kStaleFrames:
      return "stale camera frame";
    case FeatureGate::kStaleFeatures:
      return "features from an old observation";
    case FeatureGate::kRejected:
      return "malformed features rejected";
  }
  return "?";
}

}  // namespace drift::policy
