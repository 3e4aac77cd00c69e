#pragma once
// The supervisor's signals (SIGINT, SIGTERM, SIGHUP) are taken only synchronously, by the main
// thread's sigtimedwait. That needs them blocked in every thread of the process, including
// threads that a shared library starts before main() (OpenBLAS's pool through libblas.so.3):
// a process-directed SIGTERM is delivered to any thread that does not block it, and with the
// default disposition it kills driftd without the safe stop.
//
// Two layers, so that driftd is safe whatever it links:
//   1. blockSupervisorSignals() runs from a constructor of the driftd executable (see
//      driftd_main.cpp), before main() and before any thread of driftd's own code.
//   2. installSignalForwarder() replaces the default disposition by a handler that re-sends the
//      signal to the main thread (tgkill), where it stays pending until sigtimedwait takes it.
//      A thread that was started earlier and never blocked the signals therefore forwards it
//      instead of dying with it.
// checkSignalMasks() then lists the threads that still have a signal unblocked, for the log.
//
// Thread contract: blockSupervisorSignals() and installSignalForwarder() from the main thread
// before any other thread of driftd exists; checkSignalMasks() from any thread.

#include <signal.h>

#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::daemon {

// "SIGINT", "SIGTERM" or "SIGHUP" (any other number reads as SIGHUP: only these are waited for).
const char* signalName(int sig);

// SIGINT, SIGTERM and, if with_hup, SIGHUP.
sigset_t supervisorSignals(bool with_hup = true);

// pthread_sigmask(SIG_BLOCK, supervisorSignals()) in the calling thread. Async-signal-safe
// enough for a constructor: no allocation, no locale, no stdio.
void blockSupervisorSignals() noexcept;

// Installs the forwarding handler for the supervisor signals. The main thread (tid == pid) must
// block them, as blockSupervisorSignals() does.
Result<void> installSignalForwarder();

struct UnblockedThread {
  int tid = 0;
  std::string comm;     // /proc/self/task/TID/comm
  std::string signals;  // e.g. "SIGTERM SIGINT"
};

// Every thread of this process except the caller (whose mask sigtimedwait would hide: it
// unblocks the waited signals while it sleeps) that has a supervisor signal unblocked, from
// the SigBlk line of /proc/self/task/*/status. An error if /proc cannot be read.
Result<std::vector<UnblockedThread>> checkSignalMasks();

// "tid 123 (driftd): SIGTERM SIGINT; tid ..." for the log.
std::string describe(const std::vector<UnblockedThread>& threads);

}  // namespace drift::daemon
