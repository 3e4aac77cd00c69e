#include "daemon/report_writer.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "rt/telemetry.hpp"

namespace drift::daemon {

namespace {

using Json = nlohmann::ordered_json;

// JSON text of a component (see the header), or an error naming the part.
Result<Json> parsePart(const char* part, const std::string& text) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    return makeError(std::string("report: the ") + part +
                     " statistics are not valid JSON: " + e.what());
  }
}

}  // namespace

Result<ReportWriter> ReportWriter::open(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? std::string(".")
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) {
    return errnoError("--report-json '" + path + "': directory '" + dir + "'");
  }
  if (!S_ISDIR(st.st_mode)) {
    return makeError("--report-json '" + path + "': '" + dir + "' is not a directory");
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return errnoError("--report-json '" + path + "': directory '" + dir + "' is not writable");
  }
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return makeError("--report-json '" + path + "' is a directory");
    if (::access(path.c_str(), W_OK) != 0) {
      return errnoError("--report-json '" + path + "' is not writable");
    }
  }
  return ReportWriter(path);
}

Result<void> ReportWriter::write(const Wiring& w, const SupervisorOutcome& out,
                                 const Notifier& notify, const LogSink& log,
                                 const rt::LogRing& ring) const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(w.seg());
  const auto adoptions = rt::readAdoptions(*w.seg().telemetry(), 0);
  auto telemetry = parsePart("telemetry", rt::toJson(s, adoptions));
  if (!telemetry) return makeError(telemetry.error());

  Json d;
  d["config"] = w.cfg().file;
  d["hal"] = w.hal().name();
  d["source"] = w.source().name();
  d["duration_s"] = out.elapsed_s;
  d["stop_reason"] = out.stop_reason;
  d["sim_time_s"] = out.sim_time_s;
  d["safe_stop"] = out.safe_stop_reached;
  d["signals_during_shutdown"] = out.signals_during_shutdown;
  d["reloads"] = out.reloads;
  d["watchdog_pings"] = notify.watchdogPings();
  d["log_records"] = log.drained();
  d["log_records_lost"] = ring.lost();
  // The keys of the other sources stay, with their "absent" value (tools read them blindly).
  d["trajectory_chunks_published"] = 0;
  d["worker"] = nullptr;
  w.source().addToReport(d);
  d["mujoco"] = w.mujocoReport();
  d["vision"] = nullptr;
  if (const auto* v = w.vision()) {
    auto j = parsePart("vision", v->statsJson());
    if (!j) return makeError(j.error());
    d["vision"] = std::move(j.value());
  }

  d["recording"] = nullptr;
  if (const auto* rec = w.recorder()) {
    auto j = parsePart("recording", record::toJson(rec->status()));
    if (!j) return makeError(j.error());
    d["recording"] = std::move(j.value());
  }

  Json report;
  report["driftd"] = std::move(d);
  report["rt"] = {{"sched_fifo", w.rtReport().fifo},
                  {"memory_locked", w.memoryLocked()},
                  {"preempt_rt", w.env().preempt_rt},
                  {"priority", w.cfg().rt.priority}};
  report["telemetry"] = std::move(telemetry.value());

  std::ofstream f(path_);
  if (!f) return errnoError("cannot write report '" + path_ + "'");
  // Invalid UTF-8 in a config path or a HAL name must not lose the report: replace it.
  f << report.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  f.close();
  if (!f) return errnoError("cannot write report '" + path_ + "'");
  return {};
}

}  // namespace drift::daemon
