#include "rt/rt_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace drift::rt {

namespace {

std::string readFirstLine(const char* path) {
  std::ifstream in(path);
  std::string s;
  if (in) std::getline(in, s);
  return s;
}

void prefaultStack(uint32_t kib) {
  // Touch the stack now so that the loop never page-faults on it (with mlockall it stays in).
  constexpr uint32_t kMaxKib = 8192;
  const uint32_t n = kib > kMaxKib ? kMaxKib : kib;
  auto* buf = static_cast<volatile unsigned char*>(alloca(static_cast<size_t>(n) * 1024));
  for (size_t i = 0; i < static_cast<size_t>(n) * 1024; i += 4096)
    buf[i] = 0;
}

}  // namespace

RtEnvironment probeRtEnvironment() {
  RtEnvironment e;
  utsname u{};
  if (uname(&u) == 0) {
    e.kernel = std::string(u.release) + " " + u.version;
    e.preempt_rt = std::strstr(u.version, "PREEMPT_RT") != nullptr ||
                   std::strstr(u.version, "PREEMPT RT") != nullptr;
  }
  if (readFirstLine("/sys/kernel/realtime") == "1") e.preempt_rt = true;
  rlimit rl{};
  if (getrlimit(RLIMIT_RTPRIO, &rl) == 0) e.rtprio_soft = static_cast<int64_t>(rl.rlim_cur);
  if (getrlimit(RLIMIT_MEMLOCK, &rl) == 0) {
    e.memlock_soft = rl.rlim_cur == RLIM_INFINITY ? -1 : static_cast<int64_t>(rl.rlim_cur);
  }
  e.root = geteuid() == 0;
  e.isolated_cpus = readFirstLine("/sys/devices/system/cpu/isolated");
  e.governor = readFirstLine("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor");
  e.online_cpus = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  return e;
}

std::string RtEnvironment::describe() const {
  std::ostringstream os;
  os << "RT environment:\n"
     << "  kernel:         " << kernel << "\n"
     << "  PREEMPT_RT:     " << (preempt_rt ? "yes" : "no (latency is best effort)") << "\n"
     << "  RLIMIT_RTPRIO:  " << (root ? "root (any priority)" : std::to_string(rtprio_soft)) << "\n"
     << "  RLIMIT_MEMLOCK: "
     << (memlock_soft < 0 ? std::string("unlimited") : std::to_string(memlock_soft) + " bytes")
     << "\n"
     << "  isolated CPUs:  " << (isolated_cpus.empty() ? "none" : isolated_cpus) << "\n"
     << "  online CPUs:    " << online_cpus << "\n"
     << "  CPU governor:   " << (governor.empty() ? "unknown (not readable)" : governor);
  return os.str();
}

std::vector<int> nonRtCpus(const config::RtConfig& rt, const std::vector<int>& online) {
  if (!rt.nonrt_cpus.empty() || rt.cpus.empty()) {
    return rt.nonrt_cpus;
  }
  std::vector<int> out;
  for (int c : online) {
    if (std::find(rt.cpus.begin(), rt.cpus.end(), c) == rt.cpus.end()) {
      out.push_back(c);
    }
  }
  return out;
}

Result<void> lockMemory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    return errnoError(
        "mlockall(MCL_CURRENT|MCL_FUTURE) failed (raise RLIMIT_MEMLOCK, e.g. "
        "LimitMEMLOCK=infinity in the unit)");
  }
  return {};
}

RtLoop::RtLoop(Executor& exec, const config::RtConfig& rt, const config::RatesConfig& rates)
    : exec_(exec),
      rt_(rt),
      period_ns_(rates.simMax()
                     ? 0
                     : static_cast<int64_t>(std::llround(static_cast<double>(rates.tickPeriodNs()) /
                                                         rates.sim_speed))),
      max_speed_(rates.simMax()),
      ticks_per_step_(rates.ticks_per_step) {}

RtLoop::~RtLoop() {
  abort();
}

Result<RtLoopReport> RtLoop::start(bool memory_locked) {
  if (thread_.joinable()) return makeError("rt loop already started");
  stop_.store(false, std::memory_order_release);
  setup_done_.store(false, std::memory_order_release);
  setup_ = RtLoopReport{};
  setup_.memory_locked = memory_locked;
  setup_error_.clear();
  thread_ = std::thread([this] { run(); });
  while (!setup_done_.load(std::memory_order_acquire))
    usleep(1000);
  if (!setup_error_.empty()) {
    thread_.join();
    return makeError(setup_error_);
  }
  if (!memory_locked) {
    setup_.warnings.emplace_back("memory is not locked: page faults can delay the executor");
  }
  return setup_;
}

void RtLoop::run() {
  pthread_setname_np(pthread_self(), "drift-exec");
  RtLoopReport rep = setup_;
  std::string err;
  sched_param sp{};
  sp.sched_priority = rt_.priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  rep.fifo = rc == 0;
  if (!rep.fifo) {
    const std::string m = "SCHED_FIFO priority " + std::to_string(rt_.priority) +
                          " refused: " + std::strerror(rc) +
                          " (run as root or grant RLIMIT_RTPRIO, e.g. LimitRTPRIO=99)";
    if (rt_.enforce) err = m;
    rep.warnings.push_back(m + "; running with normal scheduling");
  }
  rep.affinity = true;
  if (err.empty() && !rt_.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : rt_.cpus)
      CPU_SET(c, &set);
    const int arc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (arc != 0) {
      rep.affinity = false;
      const std::string m =
          "cannot pin the executor to CPUs of rt.cpus: " + std::string(std::strerror(arc));
      if (rt_.enforce) err = m;
      rep.warnings.push_back(m);
    }
  }
  if (err.empty() && rt_.enforce && !rep.memory_locked) {
    err = "rt.enforce is true but memory could not be locked (mlockall)";
  }
  prefaultStack(rt_.stack_prefault_kib);
  setup_ = rep;
  setup_error_ = err;
  if (!err.empty()) {
    setup_done_.store(true, std::memory_order_release);
    return;
  }
  running_.store(true, std::memory_order_release);
  setup_done_.store(true, std::memory_order_release);

  uint64_t tick = 0;
  int64_t deadline = base::monotonicNs() + period_ns_;
  while (!stop_.load(std::memory_order_acquire)) {
    if (tick > 0 && lockstep_ != nullptr &&
        lockstep_->waitFromRT(static_cast<int64_t>((tick - 1) / ticks_per_step_), stop_)) {
      // Waiting for the worker is simulated time standing still, not a missed deadline.
      deadline = base::monotonicNs() + period_ns_;
      if (stop_.load(std::memory_order_acquire)) break;
    }
    if (!max_speed_) {
      base::sleepUntilMonotonicNs(deadline);
    } else if (exec_.safeStopped()) {
      usleep(1000);  // the episode is over: hold still without spinning until stop()
    }
    if (sim_stop_tick_ > 0 && tick >= sim_stop_tick_ &&
        !sim_stop_reached_.load(std::memory_order_relaxed)) {
      exec_.requestSafeStop();
      sim_stop_reached_.store(true, std::memory_order_release);
    }
    if (hang_.load(std::memory_order_relaxed)) {
      deadline = base::monotonicNs() + period_ns_;
      if (max_speed_) usleep(1000);
      continue;
    }
    const int64_t wake = base::monotonicNs();
    exec_.tickFromRT(tick, max_speed_ ? wake : deadline, wake);
    ++tick;
    deadline += period_ns_;
    const int64_t now = base::monotonicNs();
    uint64_t missed = 0;
    if (!max_speed_ && now > deadline) {
      // Skip to the next future period; the skipped periods advance the step clock too, so
      // action steps stay aligned with real time.
      missed = static_cast<uint64_t>((now - deadline) / period_ns_) + 1;
      deadline += static_cast<int64_t>(missed) * period_ns_;
      tick += missed;
    }
    exec_.noteTimingFromRT(missed);
  }
  running_.store(false, std::memory_order_release);
}

bool RtLoop::stop(double timeout_s) {
  if (!thread_.joinable()) return exec_.safeStopped();
  exec_.requestSafeStop();
  const int64_t until = base::monotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
  while (!exec_.safeStopped() && base::monotonicNs() < until && running())
    usleep(1000);
  const bool ok = exec_.safeStopped();
  abort();
  return ok;
}

void RtLoop::abort() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

}  // namespace drift::rt
