#pragma once
// `policy.builtin`: the asynchronous inference worker (docs/inference.md), parsed by
// config::loadConfig(); `features` is a copy of policy.features.

#include <cstdint>
#include <string>
#include <vector>

#include "config/features.hpp"

namespace drift::config {

enum class DelayMethod : uint8_t { kMax, kQuantile, kJacobsonKarels };

struct DelayEstimatorConfig {
  DelayMethod method = DelayMethod::kMax;
  uint32_t window = 16;
  double quantile = 0.95;
  uint32_t initial_steps = 4;
  uint32_t warmup = 1;
  uint32_t min_samples = 3;
  double jk_k = 4.0;  // rttvar multiplier
};

// kSynchronous last: a chunk's `source` field is the strategy + 1 (WorkerCore::complete).
enum class HandoffStrategy : uint8_t {
  kPrefixCopy,
  kReplace,
  kBlend,
  kEnsemble,
  kDropDelay,
  kSynchronous
};
enum class PrefixPolicy : uint8_t { kRemaining, kDelayMargin };
enum class TriggerMode : uint8_t { kAdaptive, kPeriod };
// kSimSteps: the exact, lock-step delay of the evaluation (hal.type sim and mujoco only; see
// docs/inference.md "Injected latency").
enum class LatencyMode : uint8_t { kNone, kFixed, kUniform, kLogNormal, kSimSteps };
enum class GovernorPolicy : uint8_t { kHold, kSlow, kSync };

const char* toString(HandoffStrategy s);
const char* toString(GovernorPolicy p);

struct LatencyInjection {
  LatencyMode mode = LatencyMode::kNone;
  double steps = 0.0;      // fixed; sim_steps: a whole number of action steps
  double min_steps = 0.0;  // uniform
  double max_steps = 0.0;
  double median_steps = 0;  // lognormal (heavy-tailed): median * exp(sigma * N(0,1))
  double sigma = 0.5;
  double cap_steps = 100.0;
  uint64_t seed = 1;
  // sim_steps: the chunk planned from the observation at step k0 is published at exactly
  // k0 + steps, the RT loop waiting for it (simulation only, never on hardware).
  bool lockstep() const { return mode == LatencyMode::kSimSteps; }
  uint32_t lockstepSteps() const { return static_cast<uint32_t>(steps); }
};

// policy.builtin.governor (docs/inference.md, "Delay governor"): what the worker does while the
// measured delay exceeds the largest execution offset the head was trained for.
struct GovernorConfig {
  GovernorPolicy on_excess = GovernorPolicy::kHold;
  // -1: the head's metadata `max_offset_steps` (or, without it, H - 1 with a warning).
  int max_offset_steps = -1;
  double slow_max_factor = 4.0;  // slow: the largest time stretch of the suffix
};

struct SceneConfig {
  // Empty with camera features and the head planner: there is no simulated task to score.
  std::vector<std::vector<double>> goals;
  double goal_tolerance = 0.05;
  double goal_hold_s = 0.3;
  int task_id = 0;
};

// policy.builtin.model.dtype: how the head stores and multiplies its linear weights
// (policy/head/weight_type.hpp).
enum class HeadDType : uint8_t { kF32, kBf16 };

struct WorkerConfig {
  std::string planner = "head";  // head | scripted
  // head
  std::string weights;
  std::string stats;
  int embodiment = 0;
  int threads = 1;
  std::vector<int> head_cpus;
  HeadDType head_dtype = HeadDType::kF32;
  FeatureSourceConfig features;  // policy.features
  int maxVlTokens() const {
    return features.encodedInProcess() ? features.image_tokens + features.text_tokens
                                       : static_cast<int>(features.max_tokens);
  }
  // scripted reference policy (evaluation): PD-like approach to the goal, in steps
  double scripted_gain = 0.08;
  double scripted_damping = 0.5;
  double observation_noise = 0.0;
  SceneConfig scene;
  HandoffStrategy strategy = HandoffStrategy::kPrefixCopy;
  double ensemble_m = 0.1;
  PrefixPolicy prefix_policy = PrefixPolicy::kDelayMargin;
  uint32_t prefix_margin = 2;
  TriggerMode trigger = TriggerMode::kAdaptive;
  uint32_t trigger_margin = 2;
  uint32_t period_steps = 10;
  DelayEstimatorConfig delay;
  LatencyInjection latency;
  GovernorConfig governor;
  int priority = 0;  // 0 = SCHED_OTHER; else SCHED_FIFO below rt.priority
  std::vector<int> cpus;
};

// `policy.external`: another process holds the writer lease (docs/queue.md). The section has no
// keys today; it is parsed so that a key in it is an error rather than silently ignored.
struct ExternalSourceConfig {};

}  // namespace drift::config
