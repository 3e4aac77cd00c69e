#pragma once
// Deterministic replay of a recording (driftd --replay FILE.mcap, docs/recording.md): the real
// Executor runs tick by tick, with no clock, on
//   * the recorded robot states and HAL statuses (ReplayHal feeds them back, tick by tick),
//   * the recorded chunks, published into a private queue right before the tick on which the
//     recorded executor first inspected them (their recorded epochs mapped onto the replay's),
//   * the recorded e-stop / reset / safe-stop requests and missed periods, on the same ticks,
// and the commands it writes are compared with the recorded ones bit for bit. With the
// recorded config (stored in the file) a replay of an episode recorded from activation, or of
// one started mid-run from the executor snapshot it begins with, with no record dropped,
// reproduces every command exactly; with another config (--config) it answers
// "what would this interpolation / safety setting have done" and summarises the difference.
//
// Non-RT: a tool that runs in driftd's process before anything else starts.

#include <cstdint>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::record {

struct ReplayOptions {
  std::string file;         // the recording
  std::string config_path;  // empty = the config stored in the recording
  std::string out_csv;      // optional: per tick, the replayed and the recorded positions
};

struct ReplaySummary {
  std::string file;
  std::string config;  // "recorded" or the path given
  bool from_activation = false;
  // An episode started mid-run: the executor's snapshot restored (replay from the tick after
  // snapshot_tick), or why it could not be (then the replay starts cold and may diverge).
  bool restored_snapshot = false;
  int64_t snapshot_tick = -1;
  std::string snapshot_error;
  uint32_t joints = 0;
  uint64_t ticks = 0;            // ticks replayed
  uint64_t identical_ticks = 0;  // command bit-identical to the recorded one
  uint64_t differing_ticks = 0;
  int64_t first_difference_tick = -1;
  std::vector<double> max_abs_position_diff;  // per joint, over all ticks
  uint64_t tick_gaps = 0;  // recorded ticks missing (dropped records), beyond misses
  uint64_t chunks_recorded = 0;
  uint64_t chunks_published = 0;
  uint64_t chunks_not_replayable = 0;  // not captured, or refused by the replay's writer
  // The replayed executor's telemetry.
  uint64_t adopted = 0, rejected = 0, underruns = 0, faults = 0, safety_clamps = 0;
  uint64_t recorded_adopted = 0, recorded_clamps = 0;
  bool bitIdentical() const { return ticks > 0 && differing_ticks == 0; }
};

Result<ReplaySummary> runReplay(const ReplayOptions& opts);
std::string toJson(const ReplaySummary& s);

}  // namespace drift::record
