#pragma once
// LogRing: how the RT thread logs without a logger. The executor writes fixed-size binary
// records (an event code and three integer arguments, no strings, no formatting, no I/O) into a
// bounded single-producer/single-consumer ring (base::SpscRing); a non-RT thread
// (daemon/log_sink.hpp) drains it, formats each record (formatLogRecord) and writes it to
// stderr/journald with a level.
//
// A full ring never blocks the producer: the record is dropped and counted in lost(), and the
// drain thread reports the loss as its own log line, so nothing disappears silently.
//
// Thread contract: pushFromRT() from one producer thread only (the executor); popFromNonRT()
// from one consumer thread only. lost()/pushed() from any thread.

#include <atomic>
#include <cstdint>
#include <string>

#include "base/cache_line.hpp"
#include "base/spsc_ring.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

enum class LogLevel : uint8_t { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };
const char* toString(LogLevel l);
// syslog priority (sd-daemon prefix "<N>") of a level.
int syslogPriority(LogLevel l);

// What happened; each event documents its three arguments.
enum class LogEvent : uint16_t {
  kNone = 0,
  kLifecycle = 1,      // a = old Lifecycle, b = new Lifecycle, c = FaultCode
  kFaultLatched = 2,   // a = FaultCode, b = step k, c = chunk seq held at the time
  kReset = 3,          // a = step k, b = resets so far, c = epoch
  kUnderrunStart = 4,  // a = step k, b = seq of the chunk that ran out, c = underruns so far
  kLateChunk = 5,      // a = seq; c = 1: accepted, b = measured delay; c = 0: rejected, b = k
  kSafeStop = 6,       // a = step k at standstill
  // a = RejectReason, b = seq; c = refusals not logged since the previous such line (the
  // executor logs the 1st, 2nd, 4th, 8th ... refusal).
  kChunkRejected = 7,
};

struct LogRecord {
  int64_t t_ns = 0;  // CLOCK_MONOTONIC when written
  uint64_t tick = 0;
  int64_t a = 0, b = 0, c = 0;
  LogEvent event = LogEvent::kNone;
  LogLevel level = LogLevel::kInfo;
};
static_assert(sizeof(LogRecord) == 48, "keep log records fixed-size and small");

// One line of text for a record (no level prefix). Non-RT (allocates).
std::string formatLogRecord(const LogRecord& r);

class LogRing {
 public:
  static constexpr uint32_t kCapacity = 1024;  // power of two: the ring uses all of it
  static_assert((kCapacity & (kCapacity - 1)) == 0);

  LogRing() : ring_(kCapacity) {}  // allocates the ring (configure time)
  LogRing(const LogRing&) = delete;
  LogRing& operator=(const LogRing&) = delete;

  // RT-safe. Copies the record into the ring or counts it as lost; never blocks.
  bool pushFromRT(const LogRecord& r) noexcept {
    if (ring_.tryPush(r)) return true;
    // relaxed: a statistics counter, read by the drain thread for reporting only.
    lost_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  // Non-RT consumer. Returns false when the ring is empty.
  bool popFromNonRT(LogRecord& out) noexcept { return ring_.tryPop(out); }

  uint64_t lost() const noexcept { return lost_.load(std::memory_order_relaxed); }
  // Informational: the total number of records ever accepted.
  uint64_t pushed() const noexcept { return ring_.pushedTotal(); }

 private:
  base::SpscRing<LogRecord> ring_;
  // lost_: records dropped because the ring was full (relaxed statistics); on its own line so
  // the producer's drops do not contend with the consumer's index.
  alignas(base::kCacheLine) std::atomic<uint64_t> lost_{0};
};

}  // namespace drift::rt
