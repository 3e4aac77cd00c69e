#include "record/record_status.hpp"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "base/seqlock.hpp"

namespace drift::record {

namespace {

void copyText(std::atomic<uint64_t> (&dst)[kStatusTextBytes / 8], const std::string& s) {
  char buf[kStatusTextBytes] = {};
  std::memcpy(buf, s.data(), std::min(s.size(), sizeof buf - 1));
  base::storeWords(dst, buf, sizeof buf);
}

}  // namespace

void writeText(RecorderStatusBlock& b, const std::string& path, const std::string& error) {
  // relaxed: only this thread writes text_gen; the words' release stores order it (seqlock.hpp).
  b.text_gen.store(b.text_gen.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  copyText(b.path, path);
  copyText(b.last_error, error);
  // release: the new text happens-before a reader that acquires the even value.
  b.text_gen.store(b.text_gen.load(std::memory_order_relaxed) + 1, std::memory_order_release);
}

RecorderStatus readStatus(const RecorderStatusBlock& b) {
  RecorderStatus s;
  auto ld = [](const std::atomic<uint64_t>& a) {
    return a.load(std::memory_order_relaxed);  // relaxed: statistics
  };
  // acquire: pairs with the release store that ends an episode (its counters are visible).
  s.episode = b.episode.load(std::memory_order_acquire);
  s.episodes_started = ld(b.episodes_started);
  s.episodes_finished = ld(b.episodes_finished);
  s.ticks = ld(b.ticks);
  s.chunks = ld(b.chunks);
  s.messages = ld(b.messages);
  s.file_bytes = ld(b.file_bytes);
  s.dir_bytes = ld(b.dir_bytes);
  s.dropped_ticks = ld(b.dropped_ticks);
  s.dropped_chunks = ld(b.dropped_chunks);
  s.uncaptured_chunks = ld(b.uncaptured_chunks);
  s.truncated = ld(b.truncated);
  s.refused = ld(b.refused);
  s.write_errors = ld(b.write_errors);
  s.frames = ld(b.frames);
  s.frame_bytes = ld(b.frame_bytes);
  s.dropped_frames = ld(b.dropped_frames);
  s.skipped_frames = ld(b.skipped_frames);
  s.provenance = ld(b.provenance);
  s.snapshots = ld(b.snapshots);
  s.dropped_snapshots = ld(b.dropped_snapshots);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    // acquire: pairs with the writer's release of the even value.
    const uint64_t g0 = b.text_gen.load(std::memory_order_acquire);
    if ((g0 & 1U) != 0) continue;
    char path[kStatusTextBytes];
    char err[kStatusTextBytes];
    base::loadWords(path, b.path, sizeof path);
    base::loadWords(err, b.last_error, sizeof err);
    // acquire: the re-check is ordered after the word loads (base/seqlock.hpp).
    if (b.text_gen.load(std::memory_order_acquire) != g0) continue;
    path[sizeof path - 1] = '\0';
    err[sizeof err - 1] = '\0';
    s.path = path;
    s.last_error = err;
    break;
  }
  return s;
}

std::string toJson(const RecorderStatus& s) {
  return nlohmann::json{{"episode", s.episode},
                        {"recording", s.episode != 0},
                        {"episodes_started", s.episodes_started},
                        {"episodes_finished", s.episodes_finished},
                        {"ticks", s.ticks},
                        {"chunks", s.chunks},
                        {"messages", s.messages},
                        {"file_bytes", s.file_bytes},
                        {"dir_bytes", s.dir_bytes},
                        {"dropped_ticks", s.dropped_ticks},
                        {"dropped_chunks", s.dropped_chunks},
                        {"uncaptured_chunks", s.uncaptured_chunks},
                        {"truncated", s.truncated},
                        {"refused", s.refused},
                        {"write_errors", s.write_errors},
                        {"frames", s.frames},
                        {"frame_bytes", s.frame_bytes},
                        {"dropped_frames", s.dropped_frames},
                        {"skipped_frames", s.skipped_frames},
                        {"provenance", s.provenance},
                        {"snapshots", s.snapshots},
                        {"dropped_snapshots", s.dropped_snapshots},
                        {"path", s.path},
                        {"last_error", s.last_error}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace drift::record
