#pragma once
// The recording's channels and their JSON messages (docs/recording.md lists every field). One
// place for the names, so the writer (Recorder), driftd --replay and tools/record agree.
//
// Topics (message encoding "json", schema encoding "jsonschema"):
//   /drift/activation   one message: config path, joint count, rates, the activation state
//   /drift/tick         every tick: state read, command written, statuses, chunk verdict
//   /drift/timing       periods the loop missed after a tick (only when > 0)
//   /drift/chunk        every chunk as the executor first inspected it, with its rows
//   /drift/chunk_event  adopted / rejected (reason) / superseded chunks with prefix, delay
//   /drift/event        lifecycle and fault transitions, recording start/stop
//   /drift/snapshot     the executor's state when an episode starts mid-run (replay restores it)
//   /drift/provenance   where each published chunk came from (features, frames), by chunk seq
// Camera frames (/drift/camera/<name>) are record/camera_recorder.hpp's.
// The recorded config file's text is the attachment "config.yaml".
//
// Non-RT (the writer thread and tools).

#include <optional>
#include <string>

#include "base/result.hpp"
#include "hal/robot_hal.hpp"
#include "record/mcap_writer.hpp"

namespace drift::record {

struct TickRecord;
struct ChunkCapture;
struct SnapshotRecord;
struct ChunkProvenance;

inline constexpr const char* kTopicActivation = "/drift/activation";
inline constexpr const char* kTopicTick = "/drift/tick";
inline constexpr const char* kTopicTiming = "/drift/timing";
inline constexpr const char* kTopicChunk = "/drift/chunk";
inline constexpr const char* kTopicChunkEvent = "/drift/chunk_event";
inline constexpr const char* kTopicEvent = "/drift/event";
inline constexpr const char* kTopicSnapshot = "/drift/snapshot";
inline constexpr const char* kTopicProvenance = "/drift/provenance";
inline constexpr int kRecordingFormat = 1;  // bumped when a field changes meaning

struct Channels {
  uint16_t activation = 0, tick = 0, timing = 0, chunk = 0, chunk_event = 0, event = 0,
           snapshot = 0, provenance = 0;
};
// Schemas and channels of one episode file.
Result<Channels> addChannels(McapWriter& w);

std::string activationJson(const std::string& config_path, bool from_activation,
                           const std::optional<hal::RobotState>& state, const hal::Command& hold,
                           uint64_t epoch, uint32_t joints, double motor_hz,
                           uint32_t ticks_per_step, const std::string& why);
std::string tickJson(const TickRecord& t);
std::string timingJson(const TickRecord& t);
std::string chunkJson(const ChunkCapture& c);
std::string chunkEventJson(const TickRecord& t);
std::string lifecycleJson(const TickRecord& t, uint8_t prev_lifecycle, uint8_t prev_fault);
std::string snapshotJson(const SnapshotRecord& s);
std::string provenanceJson(const ChunkProvenance& p);
std::string eventJson(const std::string& kind, uint64_t tick, int64_t k, const std::string& what);

const char* toString(hal::CommandMode m);

}  // namespace drift::record
