#pragma once
// ReportWriter: the --report-json file, written once at exit with nlohmann-json. Keys and
// meaning are documented in docs/operations.md ("The report"); tests and tools read them.
//
//   {"driftd": {config, hal, source, duration_s, safe_stop, signals_during_shutdown, reloads,
//               watchdog_pings, log_records, log_records_lost, trajectory_chunks_published,
//               worker, vision, dds_vision, + the chunk source's own keys},
//    "rt": {sched_fifo, memory_locked, preempt_rt, priority},
//    "telemetry": rt::toJson()}
//
// JSON in this daemon: objects of policy/ and daemon/ build nlohmann::ordered_json (insertion
// order kept, so the file reads like the list above); rt::toJson (below every JSON library,
// also printed by driftctl) and the vision parts hand JSON text, which is parsed here, so a
// malformed piece fails the report instead of corrupting it.
//
// Thread contract: the owner (main) thread.

#include <string>

#include "base/result.hpp"
#include "daemon/log_sink.hpp"
#include "daemon/notifier.hpp"
#include "daemon/supervisor.hpp"
#include "daemon/wiring.hpp"

namespace drift::daemon {

class ReportWriter {
 public:
  // Checks at start-up that `path` can be written: its directory exists and is writable, and
  // the path is not a directory. Creates (or truncates) nothing.
  static Result<ReportWriter> open(const std::string& path);

  const std::string& path() const { return path_; }
  // Writes the report of a finished run (the loop stopped, the sources joined).
  Result<void> write(const Wiring& w, const SupervisorOutcome& out, const Notifier& notify,
                     const LogSink& log, const rt::LogRing& ring) const;

 private:
  explicit ReportWriter(std::string path) : path_(std::move(path)) {}
  std::string path_;
};

}  // namespace drift::daemon
