#pragma once
// LogSink: driftd's only writer of log text (non-RT). Lines go to stderr; under systemd
// (JOURNAL_STREAM names our stderr) each line carries its syslog priority as an sd-daemon
// "<N>" prefix, so journald stores the level (journalctl -p warning works), and no timestamp
// (journald keeps its own). Elsewhere (a terminal, a file) each line starts with the wall
// clock in ISO 8601 with milliseconds and the UTC offset: "2026-12-22T01:13:01.123+01:00
// driftd: warning: ...".
//
// A drain thread empties the executor's rt::LogRing every few milliseconds, formats the
// records and writes them with their level; records the ring lost are reported as a warning
// with the count. The level threshold can change at run time (SIGHUP reload).
//
// Thread contract: every member may be called from any non-RT thread; never from the RT thread
// (it writes to the ring instead).

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "config/config.hpp"
#include "rt/log_ring.hpp"

namespace drift::daemon {

class LogSink {
 public:
  LogSink();
  ~LogSink();
  LogSink(const LogSink&) = delete;
  LogSink& operator=(const LogSink&) = delete;

  void setLevel(rt::LogLevel l) {
    level_.store(static_cast<uint8_t>(l), std::memory_order_relaxed);
  }
  rt::LogLevel level() const {
    return static_cast<rt::LogLevel>(level_.load(std::memory_order_relaxed));
  }
  bool journal() const { return journal_; }

  void log(rt::LogLevel l, const std::string& msg);
  void debug(const std::string& m) { log(rt::LogLevel::kDebug, m); }
  void info(const std::string& m) { log(rt::LogLevel::kInfo, m); }
  void warning(const std::string& m) { log(rt::LogLevel::kWarning, m); }
  void error(const std::string& m) { log(rt::LogLevel::kError, m); }
  // Raw text to stderr without prefix or newline (the terminal status line).
  void raw(const std::string& text);

  // Starts/stops the drain thread for `ring` (which must outlive stopDrain()). stopDrain()
  // drains what is left before it returns.
  void startDrain(rt::LogRing& ring);
  void stopDrain();
  // Records formatted so far, and records the ring reported lost.
  uint64_t drained() const { return drained_.load(std::memory_order_relaxed); }
  uint64_t lost() const;

 private:
  void drainOnce();
  void write(rt::LogLevel l, const std::string& msg);

  bool journal_ = false;
  bool line_open_ = false;  // a status line is on the terminal (guarded by mu_)
  std::mutex mu_;           // serialises whole lines on stderr
  // level_: relaxed; the threshold needs no ordering with anything else.
  std::atomic<uint8_t> level_{static_cast<uint8_t>(rt::LogLevel::kInfo)};
  rt::LogRing* ring_ = nullptr;
  std::thread drain_;
  // stop_: release by stopDrain(), acquire by the drain thread each wake-up.
  std::atomic<bool> stop_{false};
  // drained_: relaxed statistics counter (report only).
  std::atomic<uint64_t> drained_{0};
  uint64_t reported_lost_ = 0;  // drain thread only
};

rt::LogLevel toLogLevel(config::LogLevelSetting s);

// CLOCK_REALTIME `realtime_ns` as local ISO 8601 time with milliseconds and the UTC offset.
std::string isoTimestamp(int64_t realtime_ns);
// One whole line as LogSink writes it (newline included).
std::string formatLogLine(bool journal, rt::LogLevel l, const std::string& msg,
                          int64_t realtime_ns);

}  // namespace drift::daemon
