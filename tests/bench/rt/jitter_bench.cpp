// Jitter benchmark: the executor at 1 kHz (simulated robot, trajectory source writing the
// queue) and cyclictest at the same priority, period and duration, in one run. Prints the
// wake-up lateness p50/p99/max of both and their ratios (ours / cyclictest).
//
//   drift_jitter_bench [--duration S] [--priority P] [--cpu N] [--config FILE]
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "hal/sim/sim_robot.hpp"
#include "policy/source/trajectory_source.hpp"
#include "rt/executor.hpp"
#include "rt/rt_loop.hpp"
#include "rt/telemetry.hpp"

namespace {

using drift::rt::LatencySummary;

struct Args {
  double duration = 10.0;
  int priority = 80;
  int cpu = -1;
  std::string config = "config/sim-trajectory.yaml";
};

LatencySummary runExecutor(const Args& a, drift::config::Config cfg) {
  cfg.rates.action_hz = 50;
  cfg.rates.ticks_per_step = 20;  // 1 kHz
  cfg.rt.priority = a.priority;
  cfg.rt.cpus.clear();
  if (a.cpu >= 0) cfg.rt.cpus.push_back(a.cpu);
  cfg.executor.overrun_limit = 1000000;  // measure, do not stop
  auto seg = drift::rt::ShmSegment::createAnonymous(drift::rt::segmentSpecFor(cfg));
  drift::hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  if (!sim.configure() || !sim.activate()) std::exit(1);
  drift::rt::Executor exec(cfg, sim, *seg);
  if (auto r = exec.activate(); !r) {
    std::fprintf(stderr, "%s\n", r.error().c_str());
    std::exit(1);
  }
  auto src = drift::policy::TrajectorySource::create(cfg, *seg);
  if (!src) {
    std::fprintf(stderr, "%s\n", src.error().c_str());
    std::exit(1);
  }
  drift::rt::RtLoop loop(exec, cfg.rt, cfg.rates);
  const bool locked = drift::rt::lockMemory().ok();
  auto rep = loop.start(locked);
  if (!rep) {
    std::fprintf(stderr, "%s\n", rep.error().c_str());
    std::exit(1);
  }
  if (!rep->fifo) std::fprintf(stderr, "warning: executor runs without SCHED_FIFO\n");
  (void)src.value()->start();
  usleep(static_cast<useconds_t>(a.duration * 1e6));
  src.value()->stop();
  loop.abort();
  const auto s = drift::rt::snapshotTelemetry(*seg);
  std::printf("executor: %llu ticks, %llu adopted, %llu underruns, %llu overruns\n",
              static_cast<unsigned long long>(s.ticks), static_cast<unsigned long long>(s.adopted),
              static_cast<unsigned long long>(s.underruns),
              static_cast<unsigned long long>(s.overruns));
  return s.lateness;
}

LatencySummary runCyclictest(const Args& a) {
  const long loops = std::lround(a.duration * 1000.0);
  std::string cmd = "cyclictest -q -m -p " + std::to_string(a.priority) +
                    " -i 1000 -t 1 -h 1023 -l " + std::to_string(loops);
  if (a.cpu >= 0) cmd += " -a " + std::to_string(a.cpu);
  cmd += " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) {
    std::fprintf(stderr, "cannot run cyclictest (apt-get install rt-tests)\n");
    std::exit(1);
  }
  std::vector<uint64_t> bins(1024, 0);
  double max_us = 0;
  char line[512];
  bool any = false;
  while (std::fgets(line, sizeof line, p) != nullptr) {
    unsigned long us = 0;
    unsigned long long count = 0;
    if (line[0] != '#' && std::sscanf(line, "%lu %llu", &us, &count) == 2) {
      if (us < bins.size()) bins[us] += count;
      any = true;
    } else if (std::sscanf(line, "# Max Latencies: %lu", &us) == 1) {
      max_us = static_cast<double>(us);
    } else if (std::sscanf(line, "# Histogram Overflows: %llu", &count) == 1) {
      bins[1023] += count;
    }
  }
  const int rc = pclose(p);
  if (!any || rc != 0) {
    std::fprintf(stderr, "cyclictest failed (rc %d): %s\n", rc, cmd.c_str());
    std::exit(1);
  }
  // cyclictest bins are 1 us wide starting at 0 us: bin i holds [i, i+1) us like ours.
  return drift::rt::summarizeHistogram(bins.data(), static_cast<uint32_t>(bins.size()), max_us);
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--duration")
      a.duration = std::atof(argv[i + 1]);
    else if (k == "--priority")
      a.priority = std::atoi(argv[i + 1]);
    else if (k == "--cpu")
      a.cpu = std::atoi(argv[i + 1]);
    else if (k == "--config")
      a.config = argv[i + 1];
  }
  auto cfg = drift::config::loadConfig(a.config);
  if (!cfg) {
    std::fprintf(stderr, "%s\n", cfg.error().c_str());
    return 1;
  }
  std::printf("jitter: 1 kHz, SCHED_FIFO %d, %.0f s each, cpu %s\n", a.priority, a.duration,
              a.cpu >= 0 ? std::to_string(a.cpu).c_str() : "any");
  const LatencySummary ours = runExecutor(a, cfg.value());
  const LatencySummary ref = runCyclictest(a);
  std::printf("\n%-12s %10s %10s %10s %10s\n", "", "samples", "p50 us", "p99 us", "max us");
  std::printf("%-12s %10llu %10.0f %10.0f %10.0f\n", "executor",
              static_cast<unsigned long long>(ours.samples), ours.p50_us, ours.p99_us, ours.max_us);
  std::printf("%-12s %10llu %10.0f %10.0f %10.0f\n", "cyclictest",
              static_cast<unsigned long long>(ref.samples), ref.p50_us, ref.p99_us, ref.max_us);
  std::printf("%-12s %10s %10.2f %10.2f %10.2f\n", "ratio", "", ours.p50_us / ref.p50_us,
              ours.p99_us / ref.p99_us, ours.max_us / ref.max_us);
  return 0;
}
