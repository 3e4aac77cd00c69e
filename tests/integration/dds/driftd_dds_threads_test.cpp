// The scheduling of driftd's threads on a DDS robot, read by this (another) process from
// /proc/PID/task/*/{comm,stat} while driftd drives drift-ddspeer:
//   - the executor at rt.priority, the HAL's send and receive threads one below, Cyclone's own
//     threads (recv, tev, dq.builtins, ...) one below those, gc at FIFO 1
//     (hal.dds.threads defaults);
//   - without the privilege (no CAP_SYS_NICE, RLIMIT_RTPRIO 0) driftd still runs, Cyclone's
//     threads keep normal scheduling and one log line says why.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "comms/dds/cyclone_threads.hpp"
#include "tests/integration/dds/process_support.hpp"
#include "tests/support/proc_threads.hpp"

namespace {

using drift::test::slurp;
using drift::test::spawn;
using drift::test::waitChild;
namespace fs = std::filesystem;

const std::string kBin = DRIFT_BINARY_DIR_STR;
const std::string kXml = DRIFT_DDS_LOOPBACK_XML;
constexpr int kRtPriority = 30;
constexpr int kCapSysNice = 23;  // linux/capability.h

using drift::test::TaskSched;
using drift::test::threadsOf;

bool running(pid_t pid) {
  siginfo_t si{};
  return waitid(P_PID, static_cast<id_t>(pid), &si, WEXITED | WNOHANG | WNOWAIT) == 0 &&
         si.si_pid == 0;
}

// Polls driftd's threads until `ready` holds on them or driftd exits (then the last view).
std::multimap<std::string, TaskSched> waitForThreads(
    pid_t pid, const std::function<bool(const std::multimap<std::string, TaskSched>&)>& ready) {
  std::multimap<std::string, TaskSched> t;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < end && running(pid)) {
    t = threadsOf(pid);
    if (ready(t)) return t;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return t;
}

std::string describe(const std::multimap<std::string, TaskSched>& t) {
  std::string s;
  for (const auto& [comm, sc] : t)
    s += comm + "(" + std::to_string(sc.policy) + "/" + std::to_string(sc.priority) + ") ";
  return s;
}

size_t occurrences(const std::string& hay, const std::string& needle) {
  size_t n = 0;
  for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1))
    ++n;
  return n;
}

class DriftdDdsThreads : public ::testing::Test {
 protected:
  void SetUp() override {
    setenv("CYCLONEDDS_URI", ("file://" + kXml).c_str(), 1);
    dir_ = fs::temp_directory_path() / ("drift-dds-threads-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    std::ofstream(dir_ / "traj.csv") << "t,hip,knee,ankle\n"
                                        "0.0, 0.10, 0.20, 0.30\n"
                                        "1.0, 0.60, -0.30, 0.80\n"
                                        "2.0, 0.10, 0.20, 0.30\n";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  // state_timeout_ms: generous, so that a loaded machine stalling threads that run with normal
  // scheduling (the unprivileged case) rarely latches hal_stale.
  fs::path writeConfig(uint32_t domain, int state_timeout_ms = 300) {
    std::ostringstream y;
    y << "robot:\n  name: dds-threads\n  joints:\n";
    for (const char* n : {"hip", "knee", "ankle"}) {
      y << "    - {name: " << n << ", position_limits: [-2.0, 2.0], velocity_limit: 4.0, "
        << "acceleration_limit: 40.0, effort_limit: 50.0, kp: 80.0, kd: 2.5}\n";
    }
    y << "rates: {action_hz: 50, ticks_per_step: 10}\n"
      << "rt: {priority: " << kRtPriority << ", lock_memory: false}\n"
      << "queue: {shm_name: /drift-dds-threads-" << domain << "-" << getpid() << ", horizon: 25}\n"
      << "executor: {fault_state: hold, underrun: decelerate}\n"
      << "hal:\n  type: dds\n"
      << "  sim: {inertia: 0.02, damping: 0.05, initial_position: [0.1, 0.2, 0.3]}\n"
      << "  dds:\n    profile: drift_native\n    domain_id: " << domain
      << "\n    cyclonedds_config: " << kXml << "\n    state_timeout_ms: " << state_timeout_ms
      << "\n"
      << "    activate_timeout_s: 30\n"
      << "policy:\n  source: trajectory\n  trajectory: {file: traj.csv, loop: true, "
         "approach_time_s: 0.5}\n"
      // Telemetry joins the HAL's domain (one Cyclone domain per id in the process).
      << "telemetry:\n  dds: {domain_id: " << domain << ", cyclonedds_config: " << kXml << "}\n";
    const fs::path p = dir_ / ("cfg" + std::to_string(domain) + ".yaml");
    std::ofstream(p) << y.str();
    return p;
  }
  pid_t spawnPeer(const fs::path& cfg) {
    return spawn({kBin + "/hal/dds/drift-ddspeer", "--config", cfg.string(), "--duration", "60"},
                 dir_ / "peer.log");
  }
  std::vector<std::string> driftdArgs(const fs::path& cfg) const {
    return {kBin + "/daemon/driftd",
            "--config",
            cfg.string(),
            "--duration",
            "5",
            "--report-json",
            (dir_ / "report.json").string(),
            "--no-status"};
  }
  fs::path dir_;
};

// The executor runs and has set its own priority (it starts after the HAL's activation and
// names itself first), and the HAL's send thread and the receive thread that delivered a
// state have set theirs (each thread sets its own: there is a moment before).
bool halRunning(const std::multimap<std::string, TaskSched>& t) {
  auto fifo = [&t](const char* comm) {
    const auto it = t.find(comm);
    return it != t.end() && it->second.policy == SCHED_FIFO;
  };
  return fifo("drift-exec") && fifo("drift-dds-tx") && fifo("recvUC");
}

TEST_F(DriftdDdsThreads, CycloneThreadsRunBelowTheHalThreads) {
  if (const std::string why = drift::comms::dds::fifoRefusal(kRtPriority); !why.empty()) {
    GTEST_SKIP() << "this test process may not create SCHED_FIFO " << kRtPriority << " threads ("
                 << why << "): run it as root to check driftd's thread "
                 << "scheduling";
  }
  const fs::path cfg = writeConfig(213);
  const pid_t peer = spawnPeer(cfg);
  const pid_t d = spawn(driftdArgs(cfg), dir_ / "driftd.log");
  const auto t = waitForThreads(d, halRunning);
  const int rc = waitChild(d, 60);
  kill(peer, SIGTERM);
  waitChild(peer, 20);
  const std::string log = slurp(dir_ / "driftd.log");
  ASSERT_TRUE(halRunning(t)) << "driftd's threads: " << describe(t) << "\n" << log;
  EXPECT_EQ(rc, 0) << log;

  auto expectFifo = [&](const std::string& comm, int priority) {
    const auto [lo, hi] = t.equal_range(comm);
    ASSERT_NE(lo, hi) << "no thread '" << comm << "' in driftd: " << describe(t);
    for (auto it = lo; it != hi; ++it) {
      EXPECT_EQ(it->second.policy, SCHED_FIFO) << comm;
      EXPECT_EQ(it->second.priority, priority) << comm;
    }
  };
  expectFifo("drift-exec", kRtPriority);
  expectFifo("drift-dds-tx", kRtPriority - 1);
  expectFifo("recvUC", kRtPriority - 1);
  for (const char* cyclone : {"recv", "tev", "dq.builtins"})
    expectFifo(cyclone, kRtPriority - 2);
  // Created only by some Cyclone configurations; where present, at the same priority.
  for (const char* optional : {"dq.user", "xmit.user", "lease"}) {
    if (t.count(optional) > 0) expectFifo(optional, kRtPriority - 2);
  }
  expectFifo("gc", 1);
  EXPECT_EQ(log.find("keep normal scheduling"), std::string::npos) << log;
}

// No privilege: no CAP_SYS_NICE (dropped from the bounding set before exec when this test
// runs as root) and RLIMIT_RTPRIO 0, as for a plain user. Cyclone would abort on a thread it
// cannot create, so driftd must leave the fragment out, say so once and run.
TEST_F(DriftdDdsThreads, WithoutPrivilegeCycloneThreadsKeepNormalScheduling) {
  const fs::path cfg = writeConfig(214, 2000);
  const pid_t peer = spawnPeer(cfg);
  const std::vector<std::string> argv = driftdArgs(cfg);
  const fs::path log_path = dir_ / "driftd.log";
  const pid_t d = spawn(argv, log_path, [] {
    if (geteuid() == 0 && prctl(PR_CAPBSET_DROP, kCapSysNice, 0, 0, 0) != 0) return 126;
    const rlimit none{0, 0};
    return setrlimit(RLIMIT_RTPRIO, &none) != 0 ? 125 : 0;
  });
  const auto t = waitForThreads(d, [](const auto& th) {
    return th.count("drift-exec") > 0 && th.count("drift-dds-tx") > 0 && th.count("gc") > 0 &&
           th.count("tev") > 0;
  });
  const int rc = waitChild(d, 60);
  kill(peer, SIGTERM);
  waitChild(peer, 20);
  const std::string log = slurp(log_path);
  ASSERT_NE(rc, 126) << "prctl(PR_CAPBSET_DROP, CAP_SYS_NICE) failed";
  ASSERT_NE(rc, 125) << "setrlimit(RLIMIT_RTPRIO, 0) failed";
  // 0, or 3 when a fault latched during the run (every thread runs with normal scheduling on
  // a shared machine); never a start-up error (1) or Cyclone's abort (128).
  EXPECT_TRUE(rc == 0 || rc == 3) << "driftd must run without the privilege (exit " << rc << "):\n"
                                  << log;
  ASSERT_GT(t.count("drift-dds-tx"), 0U) << describe(t) << "\n" << log;
  for (const char* cyclone : {"recv", "tev", "dq.builtins", "gc", "drift-exec"}) {
    const auto [lo, hi] = t.equal_range(cyclone);
    ASSERT_NE(lo, hi) << "no thread '" << cyclone << "': " << describe(t);
    for (auto it = lo; it != hi; ++it)
      EXPECT_EQ(it->second.policy, SCHED_OTHER) << cyclone;
  }
  EXPECT_EQ(occurrences(log, "Cyclone's own threads of domain 214 keep normal scheduling"), 1U)
      << log;
  EXPECT_NE(log.find("no CAP_SYS_NICE, RLIMIT_RTPRIO 0"), std::string::npos)
      << "the line names why:\n"
      << log;
  const std::string report = slurp(dir_ / "report.json");
  EXPECT_GT(drift::test::jsonNumber(report, "ticks"), 0.0) << report;
}

}  // namespace
