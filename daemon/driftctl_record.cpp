// driftctl record start | stop | status: episodes of driftd's recorder (docs/recording.md).
#include <cinttypes>

#include "base/shm_mapping.hpp"
#include "daemon/driftctl_commands.hpp"
#include "record/record_status.hpp"

namespace drift::daemon {

namespace {

Result<base::ShmMapping> openStatus(const std::string& queue_name) {
  const std::string name = record::statusShmName(queue_name);
  auto m = base::ShmMapping::open(name, base::ShmAccess::kRead, "recorder status '" + name + "'",
                                  sizeof(record::RecorderStatusBlock));
  if (!m) {
    return makeError(m.error() + " (is recording.enabled true in driftd's config?)");
  }
  const auto* b = reinterpret_cast<const record::RecorderStatusBlock*>(m->base());
  if (b->magic != record::kRecorderStatusMagic || b->version != record::kRecorderStatusVersion) {
    return makeError("recorder status '" + name + "': not a recorder status block of version " +
                     std::to_string(record::kRecorderStatusVersion));
  }
  return m;
}

void printStatus(const record::RecorderStatus& s, std::FILE* out) {
  std::fprintf(out, "recording:   %s\n",
               s.episode != 0 ? ("episode " + std::to_string(s.episode)).c_str() : "off");
  std::fprintf(out, "file:        %s (%" PRIu64 " bytes)\n", s.path.empty() ? "-" : s.path.c_str(),
               s.file_bytes);
  std::fprintf(out,
               "episodes:    %" PRIu64 " started, %" PRIu64 " finished, %" PRIu64
               " truncated, %" PRIu64 " refused, %" PRIu64 " ended by I/O errors\n",
               s.episodes_started, s.episodes_finished, s.truncated, s.refused, s.write_errors);
  std::fprintf(out, "records:     %" PRIu64 " ticks, %" PRIu64 " chunks, %" PRIu64 " messages\n",
               s.ticks, s.chunks, s.messages);
  std::fprintf(out,
               "dropped:     %" PRIu64 " ticks, %" PRIu64 " chunks (ring full); %" PRIu64
               " chunks not captured\n",
               s.dropped_ticks, s.dropped_chunks, s.uncaptured_chunks);
  std::fprintf(out,
               "cameras:     %" PRIu64 " frames (%" PRIu64 " JPEG bytes), %" PRIu64
               " lost, %" PRIu64 " left out (max_fps)\n",
               s.frames, s.frame_bytes, s.dropped_frames, s.skipped_frames);
  std::fprintf(
      out, "provenance:  %" PRIu64 " chunks; %" PRIu64 " executor snapshots (%" PRIu64 " lost)\n",
      s.provenance, s.snapshots, s.dropped_snapshots);
  std::fprintf(out, "directory:   %" PRIu64 " bytes of recordings\n", s.dir_bytes);
  if (!s.last_error.empty()) std::fprintf(out, "last error:  %s\n", s.last_error.c_str());
}

}  // namespace

int cmdRecord(rt::ShmSegment& seg, const std::string& action, const CtlOptions& o, std::FILE* out) {
  if (action != "start" && action != "stop" && action != "status") {
    std::fprintf(stderr, "driftctl: record: expected start, stop or status, not '%s'\n",
                 action.c_str());
    return 2;
  }
  auto m = openStatus(seg.name());
  if (!m) {
    std::fprintf(stderr, "driftctl: %s\n", m.error().c_str());
    return 5;
  }
  const auto& block = *reinterpret_cast<const record::RecorderStatusBlock*>(m->base());
  const record::RecorderStatus before = record::readStatus(block);
  if (action == "status") {
    if (o.json) {
      std::fprintf(out, "%s\n", record::toJson(before).c_str());
    } else {
      printStatus(before, out);
    }
    return 0;
  }
  const bool start = action == "start";
  if (int rc = postMailbox(
          seg, start ? rt::MailboxCommand::kRecordStart : rt::MailboxCommand::kRecordStop,
          start ? "record start" : "record stop", o);
      rc != 0) {
    return rc;
  }
  // driftd handled the request before acknowledging it: the block shows the outcome.
  const record::RecorderStatus after = record::readStatus(block);
  if (start) {
    if (after.episodes_started > before.episodes_started && after.episode != 0) {
      std::fprintf(out, "recording episode %" PRIu64 " to %s\n", after.episode, after.path.c_str());
      return 0;
    }
    std::fprintf(stderr, "driftctl: record start refused by driftd: %s\n",
                 after.last_error.c_str());
    return 5;
  }
  if (before.episode == 0) {
    std::fprintf(stderr, "driftctl: record stop: no episode is being recorded\n");
    return 5;
  }
  std::fprintf(out,
               "episode %" PRIu64 " finished: %s (%" PRIu64 " bytes, %" PRIu64
               " ticks recorded, %" PRIu64 " dropped)\n",
               before.episode, after.path.c_str(), after.file_bytes, after.ticks,
               after.dropped_ticks);
  return after.last_error.empty() ? 0 : 5;
}

}  // namespace drift::daemon
