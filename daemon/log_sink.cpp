#include "daemon/log_sink.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include "base/clock.hpp"

namespace drift::daemon {

namespace {

// True when stderr is the journal stream systemd connected us to (see systemd.exec(5),
// $JOURNAL_STREAM "device:inode").
bool stderrIsJournal() {
  const char* js = std::getenv("JOURNAL_STREAM");
  if (js == nullptr) return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (::fstat(STDERR_FILENO, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev &&
         static_cast<unsigned long long>(st.st_ino) == ino;
}

}  // namespace

std::string isoTimestamp(int64_t realtime_ns) {
  const auto sec = static_cast<time_t>(realtime_ns / base::kNsPerSec);
  const int ms = static_cast<int>((realtime_ns % base::kNsPerSec) / 1'000'000);
  struct tm tm {};
  ::localtime_r(&sec, &tm);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%S", &tm);
  // UTC offsets lie within +-18 h (ISO 8601); the modulo only bounds the printed width.
  const long off_min = tm.tm_gmtoff / 60;
  const int a = static_cast<int>((off_min < 0 ? -off_min : off_min) % (24 * 60));
  char out[64];
  std::snprintf(out, sizeof out, "%s.%03d%c%02d:%02d", date, ms, off_min < 0 ? '-' : '+', a / 60,
                a % 60);
  return out;
}

std::string formatLogLine(bool journal, rt::LogLevel l, const std::string& msg,
                          int64_t realtime_ns) {
  if (journal) {
    // journald strips "<N>" and stores N as PRIORITY; it stamps the line itself and the
    // identifier comes from the unit.
    return "<" + std::to_string(rt::syslogPriority(l)) + ">" + msg + "\n";
  }
  const char* tag = l == rt::LogLevel::kInfo ? "" : rt::toString(l);
  return isoTimestamp(realtime_ns) + " driftd: " + tag + (*tag != '\0' ? ": " : "") + msg + "\n";
}

rt::LogLevel toLogLevel(config::LogLevelSetting s) {
  switch (s) {
    case config::LogLevelSetting::kDebug:
      return rt::LogLevel::kDebug;
    case config::LogLevelSetting::kInfo:
      return rt::LogLevel::kInfo;
    case config::LogLevelSetting::kWarning:
      return rt::LogLevel::kWarning;
    case config::LogLevelSetting::kError:
      return rt::LogLevel::kError;
  }
  return rt::LogLevel::kInfo;
}

LogSink::LogSink() : journal_(stderrIsJournal()) {}

LogSink::~LogSink() {
  stopDrain();
}

void LogSink::log(rt::LogLevel l, const std::string& msg) {
  if (static_cast<uint8_t>(l) < level_.load(std::memory_order_relaxed)) return;
  write(l, msg);
}

void LogSink::write(rt::LogLevel l, const std::string& msg) {
  std::lock_guard<std::mutex> g(mu_);
  if (line_open_) {
    std::fputc('\n', stderr);
    line_open_ = false;
  }
  const std::string line = formatLogLine(journal_, l, msg, base::realtimeNs());
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
}

void LogSink::raw(const std::string& text) {
  std::lock_guard<std::mutex> g(mu_);
  std::fputs(text.c_str(), stderr);
  std::fflush(stderr);
  line_open_ = true;
}

void LogSink::startDrain(rt::LogRing& ring) {
  stopDrain();
  ring_ = &ring;
  reported_lost_ = ring.lost();
  stop_.store(false, std::memory_order_release);
  drain_ = std::thread([this] {
    while (!stop_.load(std::memory_order_acquire)) {
      drainOnce();
      ::usleep(5000);
    }
    drainOnce();
  });
}

void LogSink::stopDrain() {
  stop_.store(true, std::memory_order_release);
  if (drain_.joinable()) drain_.join();
}

uint64_t LogSink::lost() const {
  return ring_ != nullptr ? ring_->lost() : 0;
}

void LogSink::drainOnce() {
  rt::LogRecord r;
  while (ring_->popFromNonRT(r)) {
    drained_.fetch_add(1, std::memory_order_relaxed);
    log(r.level, rt::formatLogRecord(r));
  }
  const uint64_t lost = ring_->lost();
  if (lost != reported_lost_) {
    log(rt::LogLevel::kWarning, "log ring full: " + std::to_string(lost - reported_lost_) +
                                    " executor log records lost (" + std::to_string(lost) +
                                    " in total)");
    reported_lost_ = lost;
  }
}

}  // namespace drift::daemon
