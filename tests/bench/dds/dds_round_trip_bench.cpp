// Command round trip through the DDS HAL on loopback: DdsHal::write() (RT side: ring push) ->
// send thread dds_write -> drift-ddspeer --echo (its listener: take, one SimRobot tick, publish
// state) -> the HAL's receive listener on Cyclone's receive thread: take, validate -> board.
// The time is measured from the command's source stamp (taken in write()) to the take of the
// state that echoes it (the same two points as ddsperf ping's stamp and its pong's take).
// Ping-pong like `ddsperf ping`: the next command is written once the echo has arrived; until
// then this thread sleeps in a futex (DdsHal::waitForRoundTrip) and leaves the CPU to the robot
// side, as ddsperf's ping thread sleeps in recvmsg.
//
//   drift_dds_rtt_bench --config tests/bench/dds/bench-native.yaml [--samples N] [--warmup N]
//                       [--json FILE] [--write-from-rt]
// --write-from-rt: hal.dds.write_from_rt (dds_write in write(), no send thread).
// Needs `drift-ddspeer --config <same file> --echo` running (run_dds_bench.sh starts both).

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "hal/dds/dds_hal.hpp"
#include "tests/support/alloc_guard.hpp"

namespace {

double percentile(std::vector<int64_t> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto idx = static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return static_cast<double>(v[std::min(idx, v.size() - 1)]);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, json_path;
  long samples = 20000, warmup = 500;
  bool write_from_rt = false;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--write-from-rt") {
      write_from_rt = true;
      --i;
    } else if (i + 1 >= argc) {
      std::fprintf(stderr, "%s needs a value\n", a.c_str());
      return 2;
    } else if (a == "--config") {
      config_path = argv[i + 1];
    } else if (a == "--samples") {
      samples = std::atol(argv[i + 1]);
    } else if (a == "--warmup") {
      warmup = std::atol(argv[i + 1]);
    } else if (a == "--json") {
      json_path = argv[i + 1];
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (config_path.empty()) {
    std::fprintf(
        stderr,
        "usage: drift_dds_rtt_bench --config FILE [--samples N] [--warmup N] [--json FILE] "
        "[--write-from-rt]\n");
    return 2;
  }
  auto cfg = drift::config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "%s\n", cfg.error().c_str());
    return 1;
  }
  const auto& dds = cfg->hal.dds;
  if (!dds) {
    std::fprintf(stderr, "%s: no hal.dds section\n", cfg->file.c_str());
    return 1;
  }
  if (dds->profile != drift::hal::WireProfileKind::kDriftNative) {
    std::fprintf(stderr, "the round-trip bench needs the drift_native profile (command echo)\n");
    return 1;
  }
  drift::hal::DdsHalConfig hal_cfg = dds.value();
  hal_cfg.write_from_rt = write_from_rt;
  drift::hal::DdsHal hal(hal_cfg, cfg->robot);
  if (auto r = hal.configure(); !r) {
    std::fprintf(stderr, "%s\n", r.error().c_str());
    return 1;
  }
  if (auto r = hal.activate(); !r) {
    std::fprintf(stderr, "%s\n", r.error().c_str());
    return 1;
  }
  drift::hal::Command cmd{};
  cmd.joints = static_cast<uint32_t>(cfg->robot.joints.size());
  for (uint32_t i = 0; i < cmd.joints; ++i) {
    cmd.kp[i] = cfg->robot.joints[i].kp;
    cmd.kd[i] = cfg->robot.joints[i].kd;
    cmd.position[i] = 0.5 * (cfg->robot.joints[i].position_min + cfg->robot.joints[i].position_max);
  }
  long lost = 0, consecutive_lost = 0;
  uint64_t write_allocs = 0;
  drift::hal::RobotState st{};
  const long total = samples + warmup;
  for (long k = 0; k < total; ++k) {
    const uint64_t before = hal.counters().round_trips;
    drift::hal::HalStatus ws = drift::hal::HalStatus::kOk;
    {
      // Heap allocations of write() on this (the RT) thread: none on the default path;
      // with --write-from-rt, Cyclone's dds_write.
      drift::test::AllocGuard guard;
      ws = hal.write(cmd);
      if (k >= warmup) write_allocs += guard.count();
    }
    if (ws != drift::hal::HalStatus::kOk) {
      ++lost;
      continue;
    }
    // Blocks (futex) like ddsperf ping's listener does, instead of polling a CPU that the
    // robot side and the receive thread need.
    const bool answered = hal.waitForRoundTrip(before, 1'000'000'000);
    if (!answered) {
      ++lost;
    }
    consecutive_lost = answered ? 0 : consecutive_lost + 1;
    if (consecutive_lost >= 10) {
      // A peer that answers nobody (or another commander it locked onto) is not a round trip.
      std::fprintf(stderr,
                   "no echo for 10 commands in a row: is drift-ddspeer --echo running "
                   "(and fresh: it answers only the first commander it saw)?\n");
      break;
    }
    (void)hal.read(st);
  }
  const drift::hal::DdsHalCounters c = hal.counters();
  (void)hal.deactivate();
  std::vector<int64_t> rtt = hal.roundTripSamples();
  if (rtt.size() > static_cast<size_t>(warmup)) rtt.erase(rtt.begin(), rtt.begin() + warmup);
  const double p50 = percentile(rtt, 0.50) / 1000.0;
  const double p99 = percentile(rtt, 0.99) / 1000.0;
  const double mx =
      rtt.empty() ? 0.0 : static_cast<double>(*std::max_element(rtt.begin(), rtt.end())) / 1000.0;
  std::printf(
      "drift dds round trip (%s, %u joints, %s): samples %zu lost %ld  median %.1f us  p99 %.1f us "
      " "
      "max %.1f us\n",
      drift::hal::toString(dds->profile), cmd.joints,
      write_from_rt ? "dds_write on the calling thread" : "send thread", rtt.size(), lost, p50, p99,
      mx);
  std::printf(
      "  heap allocations in write() on the calling thread: %.2f per command (%llu in %ld)\n",
      static_cast<double>(write_allocs) / static_cast<double>(samples),
      static_cast<unsigned long long>(write_allocs), samples);
  std::printf("  commands written %llu, coalesced %llu, states accepted %llu\n",
              static_cast<unsigned long long>(c.commands_written),
              static_cast<unsigned long long>(c.commands_coalesced),
              static_cast<unsigned long long>(c.samples_accepted));
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << "{\"samples\": " << rtt.size() << ", \"lost\": " << lost << ", \"median_us\": " << p50
        << ", \"p99_us\": " << p99 << ", \"max_us\": " << mx
        << ", \"write_from_rt\": " << (write_from_rt ? "true" : "false")
        << ", \"write_allocs_per_command\": "
        << static_cast<double>(write_allocs) / static_cast<double>(samples) << "}\n";
  }
  return rtt.empty() ? 1 : 0;
}
