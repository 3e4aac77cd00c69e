#pragma once
// One evaluation episode in simulated time: the real Executor (tick by tick) on the simulated
// robot, the real WorkerCore (asynchronous mode) or a synchronous driver, a planner, and an
// injected inference latency counted in action steps. A request begun before step k0 completes
// `latency` steps later; nothing sleeps, so an episode is deterministic for its seed and runs
// as fast as the CPU allows.
//
// Thread contract: one thread; every object of an episode is private to it.

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/worker/worker_config.hpp"

namespace drift::eval {

// How chunks are requested.
//   kAsync  the worker's code (WorkerCore): requests while the current chunk still executes;
//           the adaptive trigger (exec_horizon 0) or a fixed period of exec_horizon steps.
//   kSync   the robot executes exec_horizon actions of a chunk, then holds while the next
//           request is planned (requested only once the chunk is used up): latency is idle time.
enum class ReplanMode : uint8_t { kAsync, kSync };

struct LatencyProfile {
  std::string name;   // short id used in file names: fixed, uniform, lognormal
  std::string label;  // for tables: "fixed 5", ...
  policy::LatencyInjection injection;
};

struct EpisodeSpec {
  policy::HandoffStrategy strategy = policy::HandoffStrategy::kPrefixCopy;
  LatencyProfile latency;
  ReplanMode mode = ReplanMode::kAsync;
  uint32_t exec_horizon = 0;  // 0: adaptive trigger (async only); else replan after n actions
  uint32_t horizon = 0;       // queue H; 0 = the config's queue.horizon
  uint64_t seed = 1;          // goals, sensor noise, planner noise, latency samples
  uint32_t goals = 4;         // goals to reach; the episode ends when all are reached
  // Fixed goals (for example the head's training scene) instead of goals drawn from the seed;
  // its tolerance and hold time are used too.
  policy::SceneConfig scene;
  double max_seconds = 20.0;         // or when this much simulated time has passed
  std::string planner = "scripted";  // scripted | head (weights in the WorkerConfig)
  bool keep_trace = false;           // keep the executed command trace (for plots)
};

// What the evaluation records about one adoption, from the executed command trace.
struct AdoptionSeam {
  int64_t step = 0;        // adoption step a
  int64_t start_step = 0;  // the new chunk's start_step
  int64_t delay = 0;       // measured by the executor (k_adopt - obs_step)
  uint32_t prefix_len = 0;
  bool late = false;
  bool first = false;            // first adoption of the episode (start from rest): not a seam
  bool inside_prefix = false;    // prefix_len > 0, not late: a < start_step + prefix_len
  bool slope_in_prefix = false;  // a + 1 also inside the prefix (the slope is committed too)
  bool replaced_chunk = false;   // the previous chunk still covered a (else: robot was holding)
  double dpos = 0.0;             // max_j |executed(a) - previous source's command(a)|, rad
  double dvel = 0.0;             // max_j |executed slope - previous slope| at a, rad/s
  double seam_jerk = 0.0;        // max |third difference| of the executed steps across a, rad/s^3
  double interior_jerk = -1.0;   // the same inside the new chunk's executed segment; -1 = none
  double exec_seam_pos = -1.0;   // the executor's own row seam (telemetry), -1 = none
  double exec_seam_slope = -1.0;
};

struct EpisodeResult {
  std::string error;  // setup or planner failure; the rest is then partial
  std::vector<AdoptionSeam> adoptions;
  std::vector<int64_t> delays;  // every measured adoption delay (steps)
  uint64_t underruns = 0, underrun_ticks = 0, late_accepted = 0, late_rejected = 0;
  uint64_t adopted = 0, published = 0, publish_rejected = 0, safety_clamps = 0, faults = 0;
  uint64_t prefix_mismatch = 0, prefix_short = 0, requests = 0;
  double hold_s = 0.0;        // time with no chunk executing, after the first adoption
  double tracking_rms = 0.0;  // commanded vs true joint position (max over joints), rad
  double tracking_max = 0.0;
  uint32_t goals_target = 0, goals_reached = 0;
  bool success = false;                // every goal reached in time
  std::vector<double> time_to_goal_s;  // per reached goal (includes the goal's hold time)
  double duration_s = 0.0;
  uint32_t final_d_est = 0;
  // keep_trace: executed command per tick [ticks, D], ticks per step, and every published
  // chunk (start, rows, data) so that a handoff can be drawn against the replaced chunk.
  struct Chunk {
    uint64_t seq = 0;
    int64_t start = 0;
    uint32_t rows = 0;
    std::vector<float> data;
  };
  std::vector<double> cmd;
  std::vector<uint64_t> tick_seq;
  std::vector<Chunk> chunks;
  uint32_t dims = 0, ticks_per_step = 0;
  double action_hz = 0.0;
};

// Goals of an episode: `count` joint configurations drawn from the seed around the config's
// initial position, inside the joint limits.
std::vector<std::vector<double>> episodeGoals(const config::Config& cfg, uint64_t seed,
                                              uint32_t count);

EpisodeResult runEpisode(const config::Config& base, const policy::WorkerConfig& wbase,
                         const EpisodeSpec& spec);

}  // namespace drift::eval
