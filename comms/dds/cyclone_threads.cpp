#include "comms/dds/cyclone_threads.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

namespace drift::comms::dds {

namespace {

constexpr int kCapSysNice = 23;  // linux/capability.h

// Whether CAP_SYS_NICE is in this process's effective set (/proc/self/status CapEff).
bool hasCapSysNice() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("CapEff:", 0) == 0) {
      const uint64_t caps = std::stoull(line.substr(7), nullptr, 16);
      return ((caps >> kCapSysNice) & 1U) != 0;
    }
  }
  return false;
}

void* probeThread(void*) {
  return nullptr;
}

}  // namespace

std::string cycloneThreadsXml(const CycloneThreads& threads) {
  if (threads.empty()) return "";
  std::string x = "<CycloneDDS><Domain Id=\"any\"><Threads>";
  for (const auto& t : threads) {
    x += "<Thread Name=\"" + t.name + "\"><Scheduling><Class>realtime</Class><Priority>" +
         std::to_string(t.priority) + "</Priority></Scheduling></Thread>";
  }
  x += "</Threads></Domain></CycloneDDS>";
  return x;
}

std::string fifoRefusal(int priority) {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return "pthread_attr_init failed";
  sched_param sp{};
  sp.sched_priority = priority;
  int rc = pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
  if (rc == 0) rc = pthread_attr_setschedparam(&attr, &sp);
  if (rc == 0) rc = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
  pthread_t t{};
  if (rc == 0) rc = pthread_create(&t, &attr, &probeThread, nullptr);
  pthread_attr_destroy(&attr);
  if (rc == 0) {
    pthread_join(t, nullptr);
    return "";
  }
  std::string why = "SCHED_FIFO " + std::to_string(priority) + " refused: " + std::strerror(rc);
  if (rc == EPERM) {
    rlimit rl{};
    const bool have_limit = getrlimit(RLIMIT_RTPRIO, &rl) == 0;
    if (hasCapSysNice()) {
      why += " (CAP_SYS_NICE held: the kernel's RT throttling gives this cgroup no RT runtime)";
    } else if (have_limit) {
      why +=
          " (no CAP_SYS_NICE, RLIMIT_RTPRIO " +
          (rl.rlim_cur == RLIM_INFINITY ? std::string("unlimited") : std::to_string(rl.rlim_cur)) +
          "; run as root or grant LimitRTPRIO)";
    }
  }
  return why;
}

std::string domainConfigString(const std::string& user_sources, const std::string& fragment) {
  if (user_sources.empty()) return fragment;
  if (fragment.empty()) return user_sources;
  return user_sources + "," + fragment;
}

}  // namespace drift::comms::dds
