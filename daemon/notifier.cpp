#include "daemon/notifier.hpp"

#include <systemd/sd-daemon.h>

#include <cstdlib>

namespace drift::daemon {

Notifier::Notifier() {
  const char* sock = std::getenv("NOTIFY_SOCKET");
  enabled_ = sock != nullptr && *sock != '\0';
  uint64_t usec = 0;
  // > 0 only if $WATCHDOG_USEC is set and $WATCHDOG_PID (if set) is this process.
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = usec;
}

void Notifier::send(const std::string& msg) {
  if (!enabled_) return;
  // unset_environment = 0: threads started later (and tests) still see the socket.
  (void)sd_notify(0, msg.c_str());
}

void Notifier::ready(const std::string& status) {
  send("READY=1\nSTATUS=" + status);
}

void Notifier::status(const std::string& status) {
  send("STATUS=" + status);
}

void Notifier::watchdog() {
  if (watchdog_usec_ == 0) return;
  ++pings_;
  send("WATCHDOG=1");
}

void Notifier::stopping(const std::string& status) {
  send("STOPPING=1\nSTATUS=" + status);
}

void Notifier::reloading(const std::string& status) {
  send("RELOADING=1\nSTATUS=" + status);
}

}  // namespace drift::daemon
