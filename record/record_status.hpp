#pragma once
// RecorderStatusBlock: the recorder's counters in a small shm object of their own,
// "<queue.shm_name>-record", created by driftd when recording.enabled and read by
// `driftctl record status` (read-only mapping). Kept apart from the telemetry block so that the
// queue segment's layout does not change with it.
//
// Writers: driftd's recorder writer thread and the supervisor (start/stop), relaxed stores of
// statistics; the path and the last error are strings guarded by a seqlock word (text_gen: odd
// while being rewritten; release after, acquire by readers before and after copying).

#include <atomic>
#include <cstdint>
#include <string>

namespace drift::record {

inline constexpr uint64_t kRecorderStatusMagic = 0x31534552544649ULL;  // "IFTRES1"
inline constexpr uint32_t kRecorderStatusVersion = 2;

inline constexpr size_t kStatusTextBytes = 512;

struct RecorderStatusBlock {
  uint64_t magic;
  uint32_t version;
  uint32_t reserved;
  // Statistics: relaxed stores by the writer thread / supervisor, relaxed loads by observers.
  // episode: id of the episode being recorded, 0 = none; release-stored after the counters and
  // text of a start or an end, acquire-loaded first by readStatus().
  std::atomic<uint64_t> episode;
  std::atomic<uint64_t> episodes_started;   // files opened
  std::atomic<uint64_t> episodes_finished;  // files closed with their summary
  std::atomic<uint64_t> ticks;              // tick records written (this driftd)
  std::atomic<uint64_t> chunks;             // chunk captures written
  std::atomic<uint64_t> messages;           // MCAP messages written
  std::atomic<uint64_t> file_bytes;         // bytes of the current (or last) file
  std::atomic<uint64_t> dir_bytes;          // *.mcap bytes in recording.dir at the last check
  std::atomic<uint64_t> dropped_ticks;      // tick records lost to a full ring
  std::atomic<uint64_t> dropped_chunks;     // chunk captures lost to a full ring
  std::atomic<uint64_t> uncaptured_chunks;  // chunks whose rows changed while copied / too big
  std::atomic<uint64_t> truncated;          // episodes ended by recording.max_file_bytes
  std::atomic<uint64_t> refused;            // starts refused (max_dir_bytes, I/O error, ...)
  std::atomic<uint64_t> write_errors;       // I/O errors that ended an episode
  std::atomic<uint64_t> frames;             // camera frames written (JPEG)
  std::atomic<uint64_t> frame_bytes;        // their JPEG bytes
  std::atomic<uint64_t> dropped_frames;     // frames lost: replaced before read, busy board, encode
  std::atomic<uint64_t> skipped_frames;     // frames left out by recording.cameras.max_fps
  std::atomic<uint64_t> provenance;         // chunk provenance records written
  std::atomic<uint64_t> snapshots;          // executor snapshots written (mid-run starts)
  std::atomic<uint64_t> dropped_snapshots;  // snapshots lost to a full ring
  std::atomic<uint64_t> text_gen;           // word seqlock (base/seqlock.hpp) of the two texts
  // NUL-terminated texts as 8-byte atomic words, so a reader racing the writer is no data race.
  std::atomic<uint64_t> path[kStatusTextBytes / 8];        // current or last file
  std::atomic<uint64_t> last_error[kStatusTextBytes / 8];  // why the last start was refused / ended
};

static_assert(std::atomic<uint64_t>::is_always_lock_free);

// A consistent copy of the block (non-RT; retries while the strings are rewritten).
struct RecorderStatus {
  uint64_t episode = 0, episodes_started = 0, episodes_finished = 0, ticks = 0, chunks = 0,
           messages = 0, file_bytes = 0, dir_bytes = 0, dropped_ticks = 0, dropped_chunks = 0,
           uncaptured_chunks = 0, truncated = 0, refused = 0, write_errors = 0, frames = 0,
           frame_bytes = 0, dropped_frames = 0, skipped_frames = 0, provenance = 0, snapshots = 0,
           dropped_snapshots = 0;
  std::string path, last_error;
};
RecorderStatus readStatus(const RecorderStatusBlock& b);
// As a JSON object (the report's "recording", driftctl record status --json).
std::string toJson(const RecorderStatus& s);
void writeText(RecorderStatusBlock& b, const std::string& path, const std::string& error);

inline std::string statusShmName(const std::string& queue_shm_name) {
  return queue_shm_name + "-record";
}

}  // namespace drift::record
