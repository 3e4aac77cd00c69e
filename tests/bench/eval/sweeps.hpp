#pragma once
// The evaluation's sweeps: handoff strategy x latency profile, execution horizon (synchronous
// against asynchronous), and the DrifOv head on the sim features. Every cell runs the same
// seeds (episode e uses seed + e), so strategies are compared on the same goals, sensor noise
// and latency sample streams.

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/worker/worker_config.hpp"
#include "tests/bench/eval/episode.hpp"
#include "tests/bench/eval/metrics.hpp"

namespace drift::eval {

struct EvalOptions {
  uint64_t seed = 1;
  uint32_t episodes = 5;        // per cell of the strategy and horizon sweeps
  uint32_t goals = 4;           // per episode
  double episode_s = 20.0;      // time limit of an episode (simulated)
  uint32_t sweep_horizon = 64;  // queue H of the horizon sweep (n = 40 needs H > 40 + delay)
  std::string horizon_latency = "uniform";  // latency profile of the horizon sweep
  std::vector<uint32_t> horizons = {1, 2, 5, 10, 20, 40};
  uint32_t head_episodes = 3;
  std::string weights, stats;  // the head; empty = the head sweep is not run
  // The head's scene (the goals it was trained on: <weights dir>/scene.yaml); empty = random
  // goals from the seed like the scripted runs.
  policy::SceneConfig head_scene;
  bool strategy_sweep = true, horizon_sweep = true, head_sweep = true;
  // Also run the strategy sweep with the joints' acceleration limits removed from the safety
  // filter, to separate the strategies' own seams from what the filter makes of them.
  bool filter_isolation = true;
  bool verbose = true;  // progress on stderr
};

const std::vector<policy::HandoffStrategy>& allStrategies();
// fixed (5 steps), uniform (3..8), lognormal (median 4, sigma 0.6, cap 20).
std::vector<LatencyProfile> latencyProfiles();
const LatencyProfile* findProfile(const std::vector<LatencyProfile>& p, const std::string& name);

struct StrategyCell {
  policy::HandoffStrategy strategy{};
  LatencyProfile latency;
  CellStats stats;
  EpisodeResult example;  // episode 0 with its trace (for the handoff plot)
};

struct HorizonCell {
  ReplanMode mode = ReplanMode::kAsync;
  bool no_accel = false;  // safety filter without acceleration limits
  uint32_t n = 0;
  CellStats stats;
};

struct HeadCell {
  policy::HandoffStrategy strategy{};
  bool no_accel = false;  // safety filter without acceleration limits
  CellStats stats;
};

struct EvalResults {
  std::vector<StrategyCell> strategy;
  std::vector<StrategyCell> strategy_no_accel;  // filter_isolation: acceleration limits off
  std::vector<HorizonCell> horizon;
  std::vector<HeadCell> head;
  std::string head_note;  // why the head sweep did not run, or what it ran
  uint32_t base_horizon = 0;
};

// The same robot config without acceleration limits (safety filter: position and velocity only).
config::Config withoutAccelerationLimits(const config::Config& cfg);
// Reads a scene file (goals, goal_tolerance, goal_hold_s, task_id), as written next to a trained
// head. An empty path or a missing file gives an empty scene.
Result<policy::SceneConfig> loadScene(const std::string& path, size_t joints);

// Runs `episodes` episodes of `spec` with seeds seed .. seed + episodes - 1.
CellStats runCell(const config::Config& cfg, const policy::WorkerConfig& w, EpisodeSpec spec,
                  uint32_t episodes, EpisodeResult* example);

EvalResults runAll(const config::Config& cfg, const policy::WorkerConfig& w, const EvalOptions& o);

}  // namespace drift::eval
