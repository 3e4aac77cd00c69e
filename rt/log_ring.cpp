#include "rt/log_ring.hpp"

#include <string>

namespace drift::rt {

const char* toString(LogLevel l) {
  switch (l) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kError:
      return "error";
  }
  return "unknown";
}

int syslogPriority(LogLevel l) {
  switch (l) {
    case LogLevel::kDebug:
      return 7;  // LOG_DEBUG
    case LogLevel::kInfo:
      return 6;  // LOG_INFO
    case LogLevel::kWarning:
      return 4;  // LOG_WARNING
    case LogLevel::kError:
      return 3;  // LOG_ERR
  }
  return 6;
}

std::string formatLogRecord(const LogRecord& r) {
  const std::string at = " (tick " + std::to_string(r.tick) + ")";
  switch (r.event) {
    case LogEvent::kLifecycle:
      return std::string("lifecycle: ") + toString(static_cast<Lifecycle>(r.a)) + " -> " +
             toString(static_cast<Lifecycle>(r.b)) +
             (r.c != 0 ? std::string(" (fault ") + toString(static_cast<FaultCode>(r.c)) + ")"
                       : std::string()) +
             at;
    case LogEvent::kFaultLatched:
      return std::string("executor: fault latched: ") + toString(static_cast<FaultCode>(r.a)) +
             " at step " + std::to_string(r.b) + ", chunk seq " + std::to_string(r.c) +
             " dropped; holding the safe state until reset" + at;
    case LogEvent::kReset:
      return "executor: fault cleared by reset at step " + std::to_string(r.a) + " (reset #" +
             std::to_string(r.b) + ", epoch " + std::to_string(r.c) + ")" + at;
    case LogEvent::kUnderrunStart:
      return "executor: underrun at step " + std::to_string(r.a) + ": chunk seq " +
             std::to_string(r.b) + " ran out and no newer chunk covers the step (underrun #" +
             std::to_string(r.c) + ")" + at;
    case LogEvent::kLateChunk:
      if (r.c != 0) {
        return "executor: late chunk seq " + std::to_string(r.a) + " accepted: measured delay " +
               std::to_string(r.b) + " steps is past its committed prefix" + at;
      }
      return "executor: late chunk seq " + std::to_string(r.a) + " rejected at step " +
             std::to_string(r.b) + " (past its committed prefix; the current chunk continues)" + at;
    case LogEvent::kSafeStop:
      return "executor: safe stop reached (standstill) at step " + std::to_string(r.a) + at;
    case LogEvent::kChunkRejected:
      return std::string("executor: chunk seq ") + std::to_string(r.b) +
             " rejected: " + toString(static_cast<RejectReason>(r.a)) +
             " (the current chunk continues; " + std::to_string(r.c) + " more rejection" +
             (r.c == 1 ? "" : "s") + " since the last such line)" + at;
    case LogEvent::kNone:
      break;
  }
  return "executor: unknown log event " + std::to_string(static_cast<unsigned>(r.event)) + at;
}

}  // namespace drift::rt
