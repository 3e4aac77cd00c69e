#pragma once
// Notifier: driftd's side of the systemd notify protocol (sd_notify(3) from libsystemd).
// Outside systemd ($NOTIFY_SOCKET unset) every call is a cheap no-op.
//
// Thread contract: the supervisor thread only (non-RT).

#include <cstdint>
#include <string>

namespace drift::daemon {

class Notifier {
 public:
  Notifier();

  bool enabled() const { return enabled_; }
  // Watchdog period systemd expects pings within ($WATCHDOG_USEC), 0 = no watchdog.
  uint64_t watchdogUsec() const { return watchdog_usec_; }

  void ready(const std::string& status);
  void status(const std::string& status);
  void watchdog();
  void stopping(const std::string& status);
  void reloading(const std::string& status);

  uint64_t watchdogPings() const { return pings_; }

 private:
  void send(const std::string& msg);

  bool enabled_ = false;
  uint64_t watchdog_usec_ = 0;
  uint64_t pings_ = 0;
};

}  // namespace drift::daemon
