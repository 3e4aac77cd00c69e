#include "daemon/signal_guard.hpp"

#include <dirent.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>

namespace drift::daemon {

namespace {

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

// Runs in whichever thread the kernel picked because it did not block `sig`; re-sends the
// signal to the main thread, which blocks it and takes it with sigtimedwait. Only
// async-signal-safe calls (getpid, syscall) and errno saved around them.
void forward(int sig) {
  const int saved = errno;
  const pid_t pid = ::getpid();
  ::syscall(SYS_tgkill, pid, pid, sig);
  errno = saved;
}

}  // namespace

const char* signalName(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
}

sigset_t supervisorSignals(bool with_hup) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  if (with_hup) sigaddset(&set, SIGHUP);
  return set;
}

void blockSupervisorSignals() noexcept {
  const sigset_t set = supervisorSignals(true);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

Result<void> installSignalForwarder() {
  if (::gettid() != ::getpid()) {
    return makeError(
        "installSignalForwarder: must run on the main thread (it receives the "
        "forwarded signals)");
  }
  struct sigaction sa {};
  sa.sa_handler = forward;
  sa.sa_flags = SA_RESTART;
  // While the handler runs, a second supervisor signal waits instead of nesting.
  sa.sa_mask = supervisorSignals(true);
  for (int sig : kSignals) {
    if (::sigaction(sig, &sa, nullptr) != 0) {
      return errnoError(std::string("sigaction(") + signalName(sig) + ")");
    }
  }
  return {};
}

Result<std::vector<UnblockedThread>> checkSignalMasks() {
  std::unique_ptr<DIR, int (*)(DIR*)> dir(::opendir("/proc/self/task"), ::closedir);
  if (!dir) return errnoError("cannot list /proc/self/task");
  const pid_t self = ::gettid();
  std::vector<UnblockedThread> out;
  // Our own DIR stream, read by one thread.
  // NOLINTNEXTLINE(concurrency-mt-unsafe)
  while (const dirent* e = ::readdir(dir.get())) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    const int tid = std::atoi(e->d_name);
    if (tid == self) continue;
    const std::string base = std::string("/proc/self/task/") + e->d_name;
    std::ifstream status(base + "/status");
    if (!status) continue;  // the thread exited since readdir
    std::string line;
    bool found = false;
    unsigned long long blocked = 0;
    while (std::getline(status, line)) {
      if (line.rfind("SigBlk:", 0) != 0) continue;
      char* end = nullptr;
      blocked = std::strtoull(line.c_str() + 7, &end, 16);
      found = end != line.c_str() + 7;
      break;
    }
    if (!found) return makeError(base + "/status: no readable SigBlk line");
    UnblockedThread t;
    for (int sig : kSignals) {
      // SigBlk is a hex mask with bit (sig - 1) set for a blocked signal.
      if ((blocked & (1ULL << (sig - 1))) == 0) {
        if (!t.signals.empty()) t.signals += ' ';
        t.signals += signalName(sig);
      }
    }
    if (t.signals.empty()) continue;
    t.tid = tid;
    std::ifstream comm(base + "/comm");
    std::getline(comm, t.comm);
    out.push_back(std::move(t));
  }
  return out;
}

std::string describe(const std::vector<UnblockedThread>& threads) {
  std::string s;
  for (const auto& t : threads) {
    if (!s.empty()) s += "; ";
    s += "tid " + std::to_string(t.tid) + " (" + t.comm + "): " + t.signals;
  }
  return s;
}

}  // namespace drift::daemon
