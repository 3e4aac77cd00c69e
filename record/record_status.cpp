#include "record/record_status.hpp"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

namespace drift::record {

namespace {

void copyText(char (&dst)[512], const std::string& s) {
  const size_t n = std::min(s.size(), sizeof dst - 1);
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

}  // namespace

void writeText(RecorderStatusBlock& b, const std::string& path, const std::string& error) {
  // relaxed + release fence: the odd value is visible before the text changes.
  b.text_gen.store(b.text_gen.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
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
  for (int attempt = 0; attempt < 1000; ++attempt) {
    // acquire: pairs with the writer's release of the even value.
    const uint64_t g0 = b.text_gen.load(std::memory_order_acquire);
    if ((g0 & 1U) != 0) continue;
    char path[512];
    char err[512];
    std::memcpy(path, b.path, sizeof path);
    std::memcpy(err, b.last_error, sizeof err);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (b.text_gen.load(std::memory_order_relaxed) != g0) continue;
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
                        {"path", s.path},
                        {"last_error", s.last_error}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace drift::record
