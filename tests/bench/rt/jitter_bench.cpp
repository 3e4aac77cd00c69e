// Jitter benchmark: the executor at 1 kHz next to cyclictest, both running at the same time on
// different CPUs, swapped every block. The executor runs with the chunk source of --config
// in the same process (default config/sim.yaml: the demo head in the builtin inference
// worker), so its wake-up lateness includes whatever the head does to it; cyclictest is its
// own process at the same priority and period and sees the same machine. Each block gives
// one executor p99 and one cyclictest p99 measured over the same second; the benchmark
// prints them per block and the median and spread of their ratio (executor / cyclictest).
//
//   drift_jitter_bench [--blocks N] [--block-s S] [--priority P] [--cpus A,B] [--config F]
#include <dirent.h>
#include <sched.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "base/cli.hpp"
#include "config/config.hpp"
#include "hal/sim/sim_robot.hpp"
#include "policy/source/chunk_source.hpp"
#include "rt/executor.hpp"
#include "rt/rt_loop.hpp"
#include "rt/telemetry.hpp"

namespace {

using drift::rt::LatencySummary;
using Hist = std::vector<uint64_t>;

struct Args {
  int blocks = 24;
  double block_s = 1.0;
  int priority = 80;
  std::vector<int> cpus{0, 1};
  std::string config = "config/sim.yaml";
};

[[noreturn]] void die(const std::string& m) {
  std::fprintf(stderr, "drift_jitter_bench: %s\n", m.c_str());
  std::exit(1);
}

// The kernel thread id of this process's thread named `name` (pthread_setname_np), or -1.
pid_t findThread(const char* name) {
  DIR* d = opendir("/proc/self/task");
  if (d == nullptr) {
    return -1;
  }
  pid_t found = -1;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') {
      continue;
    }
    std::ifstream in(std::string("/proc/self/task/") + e->d_name + "/comm");
    std::string comm;
    if (std::getline(in, comm) && comm == name) {
      found = static_cast<pid_t>(std::atoi(e->d_name));
    }
  }
  closedir(d);
  return found;
}

void pin(pid_t tid, int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(tid, sizeof set, &set) != 0) {
    die("cannot pin to cpu " + std::to_string(cpu));
  }
}

struct Block {
  Hist hist;
  double max_us = 0;  // exact
};

// One cyclictest run of `loops` 1 ms periods pinned to `cpu`: its 1 us histogram and maximum.
Block runCyclictest(const Args& a, long loops, int cpu) {
  const std::string cmd = "cyclictest -q -m -p " + std::to_string(a.priority) +
                          " -i 1000 -t 1 -h 1023 -l " + std::to_string(loops) + " -a " +
                          std::to_string(cpu) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) {
    die("cannot run cyclictest (apt-get install rt-tests)");
  }
  Block out;
  Hist& bins = out.hist;
  bins.assign(drift::rt::kLatencyBins, 0);
  char line[512];
  bool any = false;
  while (std::fgets(line, sizeof line, p) != nullptr) {
    unsigned long us = 0;
    unsigned long long count = 0;
    if (line[0] != '#' && std::sscanf(line, "%lu %llu", &us, &count) == 2) {
      // cyclictest bins are 1 us wide from 0 us: bin i holds [i, i+1) us like the executor's.
      bins[std::min<unsigned long>(us, bins.size() - 1)] += count;
      any = true;
    } else if (std::sscanf(line, "# Histogram Overflows: %llu", &count) == 1) {
      bins.back() += count;
    } else if (std::sscanf(line, "# Max Latencies: %lu", &us) == 1) {
      out.max_us = static_cast<double>(us);
    }
  }
  const int rc = pclose(p);
  if (!any || rc != 0) {
    die("cyclictest failed (rc " + std::to_string(rc) + "): " + cmd);
  }
  return out;
}

LatencySummary summarize(const Hist& h, double max_us) {
  return drift::rt::summarizeHistogram(h.data(), static_cast<uint32_t>(h.size()), max_us);
}

// The executor's lateness histogram and its running maximum.
Block executorBlock(drift::rt::ShmSegment& seg) {
  const auto s = drift::rt::snapshotTelemetry(seg);
  return {{s.lateness_hist.begin(), s.lateness_hist.end()}, s.lateness.max_us};
}

// A block's maximum: the running maximum if it rose during the block (exact), else the upper
// edge of the block's highest non-empty bin (the maximum of an earlier block is larger).
double blockMax(const Block& before, const Block& after, const Hist& h) {
  if (after.max_us > before.max_us) {
    return after.max_us;
  }
  for (size_t i = h.size(); i-- > 0;) {
    if (h[i] != 0) {
      return static_cast<double>(i + 1);
    }
  }
  return 0;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

void add(Hist& into, const Hist& h) {
  for (size_t i = 0; i < into.size(); ++i) {
    into[i] += h[i];
  }
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app{"executor (with its chunk source in-process) vs cyclictest, interleaved blocks"};
  app.add_option("--blocks", a.blocks, "blocks (even: each CPU assignment equally often)")
      ->check(CLI::Range(2, 100000));
  app.add_option("--block-s", a.block_s, "seconds per block")
      ->check(drift::base::positiveNumber("number of seconds", "SECONDS > 0"));
  app.add_option("--priority", a.priority, "SCHED_FIFO priority of both")->check(CLI::Range(1, 99));
  app.add_option("--cpus", a.cpus, "the two CPUs the executor and cyclictest swap between")
      ->delimiter(',')
      ->expected(2);
  app.add_option("--config", a.config, "driftd config: robot, rates, chunk source");
  CLI11_PARSE(app, argc, argv);

  auto loaded = drift::config::loadConfig(a.config);
  if (!loaded) {
    die(loaded.error());
  }
  drift::config::Config cfg = loaded.value();
  cfg.rt.priority = a.priority;
  cfg.rt.cpus = {a.cpus[0]};
  cfg.executor.overrun_limit = 1000000;  // measure, do not stop
  const bool locked = cfg.rt.lock_memory && drift::rt::lockMemory().ok();
  auto seg = drift::rt::ShmSegment::createAnonymous(drift::rt::segmentSpecFor(cfg));
  drift::hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  if (!sim.configure() || !sim.activate()) {
    die("sim HAL failed to start");
  }
  drift::rt::Executor exec(cfg, sim, *seg);
  if (auto r = exec.activate(); !r) {
    die(r.error());
  }
  auto src = drift::policy::makeChunkSource(cfg, *seg);
  if (!src) {
    die(src.error());
  }
  drift::rt::RtLoop loop(exec, cfg.rt, cfg.rates);
  auto rep = loop.start(locked);
  if (!rep) {
    die(rep.error());
  }
  if (auto r = src.value()->start(); !r) {
    die(r.error());
  }
  const pid_t exec_tid = findThread("drift-exec");
  if (exec_tid < 0) {
    die("no drift-exec thread");
  }
  std::printf("jitter: %s (source %s), 1 kHz, SCHED_FIFO %d%s%s, %d blocks x %.1f s, CPUs %d/%d\n",
              a.config.c_str(), cfg.policy.source.c_str(), a.priority, rep->fifo ? "" : " REFUSED",
              locked ? ", memory locked" : ", memory NOT locked", a.blocks, a.block_s, a.cpus[0],
              a.cpus[1]);
  usleep(1000000);  // the worker's first plans and the first adoptions are start-up

  const long loops = std::lround(a.block_s * 1000.0);
  std::vector<double> ratios;
  std::vector<double> by_cpu[2];
  Hist all_exec(drift::rt::kLatencyBins, 0);
  Hist all_cyc(drift::rt::kLatencyBins, 0);
  double max_exec = 0;
  double max_cyc = 0;
  std::printf("\n%5s %4s %4s %9s %9s %9s %9s %7s\n", "block", "exec", "cyc", "exec p99", "cyc p99",
              "exec max", "cyc max", "ratio");
  for (int b = 0; b < a.blocks; ++b) {
    const int ce = a.cpus[b % 2];
    const int cc = a.cpus[(b + 1) % 2];
    pin(exec_tid, ce);
    usleep(20000);  // let the migration settle before the block's samples count
    const Block before = executorBlock(*seg);
    const Block cyc = runCyclictest(a, loops, cc);
    const Block after = executorBlock(*seg);
    Hist ex = after.hist;
    for (size_t i = 0; i < ex.size(); ++i) {
      ex[i] -= before.hist[i];
    }
    add(all_exec, ex);
    add(all_cyc, cyc.hist);
    const LatencySummary se = summarize(ex, blockMax(before, after, ex));
    const LatencySummary sc = summarize(cyc.hist, cyc.max_us);
    max_exec = std::max(max_exec, se.max_us);
    max_cyc = std::max(max_cyc, sc.max_us);
    const double r = se.p99_us / sc.p99_us;
    ratios.push_back(r);
    by_cpu[b % 2].push_back(r);
    std::printf("%5d %4d %4d %9.0f %9.0f %9.0f %9.0f %7.2f\n", b, ce, cc, se.p99_us, sc.p99_us,
                se.max_us, sc.max_us, r);
    std::fflush(stdout);
  }
  src.value()->stop();
  loop.abort();
  const auto t = drift::rt::snapshotTelemetry(*seg);
  const LatencySummary pe = summarize(all_exec, max_exec);
  const LatencySummary pc = summarize(all_cyc, max_cyc);
  std::printf("\nexecutor: %llu ticks, %llu chunks adopted, %llu overruns\n",
              static_cast<unsigned long long>(t.ticks), static_cast<unsigned long long>(t.adopted),
              static_cast<unsigned long long>(t.overruns));
  std::printf(
      "p99 ratio per block (executor / cyclictest): median %.2f, IQR %.2f-%.2f, "
      "min %.2f, max %.2f\n",
      quantile(ratios, 0.5), quantile(ratios, 0.25), quantile(ratios, 0.75), quantile(ratios, 0.0),
      quantile(ratios, 1.0));
  std::printf("  executor on cpu %d: median %.2f; on cpu %d: median %.2f\n", a.cpus[0],
              quantile(by_cpu[0], 0.5), a.cpus[1], quantile(by_cpu[1], 0.5));
  std::printf(
      "pooled: executor p50 %.0f p99 %.0f max %.0f us, cyclictest p50 %.0f p99 %.0f "
      "max %.0f us (ratio p99 %.2f)\n",
      pe.p50_us, pe.p99_us, pe.max_us, pc.p50_us, pc.p99_us, pc.max_us, pe.p99_us / pc.p99_us);
  std::printf(
      "(an executor max of 1024 is the overflow bin, >= 1023 us; exact when it set the "
      "run's maximum)\n");
  return 0;
}
