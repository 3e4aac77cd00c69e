// drift-ddspeer: plays the robot of a DdsHal profile on DDS (see docs/dds.md).
//
//   drift-ddspeer --config FILE [--duration S] [--echo] [--keep-name-order]
//                 [--fault none|bad-crc|bad-header|wrong-size|nan|clock-jump] [--fault-every N]
//                 [--second-publisher] [--fault-bits N] [--pause-after S --pause-for S]
//                 [--stats-json FILE]
// It reads the same YAML as driftd (robot, rates, hal.sim for the dynamics, hal.dds for the
// profile, domain and Cyclone config). SIGUSR1 stops publishing state, SIGUSR2 resumes it,
// SIGINT/SIGTERM end it.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

#include "hal/dds/peer/dds_peer.hpp"

namespace {

std::atomic<bool> g_stop{false};  // relaxed: set by a signal handler, polled by the loop
std::atomic<int> g_publish{-1};   // relaxed: -1 no request, 0 stop, 1 resume (signals)

void onSignal(int sig) {
  if (sig == SIGUSR1) {
    g_publish.store(0, std::memory_order_relaxed);
  } else if (sig == SIGUSR2) {
    g_publish.store(1, std::memory_order_relaxed);
  } else {
    g_stop.store(true, std::memory_order_relaxed);
  }
}

int usage(const char* why) {
  std::fprintf(stderr,
               "drift-ddspeer: %s\nusage: drift-ddspeer --config FILE [--duration S] [--echo] "
               "[--keep-name-order] [--fault KIND] [--fault-every N] [--second-publisher] "
               "[--fault-bits N] [--pause-after S --pause-for S] [--stats-json FILE]\n",
               why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, stats_path;
  double duration = 0.0, pause_after = -1.0, pause_for = 0.0;
  drift::hal::PeerOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--echo") {
      opt.echo = true;
    } else if (a == "--keep-name-order") {
      opt.reverse_names = false;
    } else if (a == "--second-publisher") {
      opt.second_publisher = true;
    } else if ((v = next()) == nullptr) {
      return usage(("missing value for " + a).c_str());
    } else if (a == "--config") {
      config_path = v;
    } else if (a == "--duration") {
      duration = std::atof(v);
    } else if (a == "--fault") {
      auto f = drift::hal::parsePeerFault(v);
      if (!f) return usage(f.error().c_str());
      opt.fault = f.value();
    } else if (a == "--fault-every") {
      opt.fault_every = static_cast<uint32_t>(std::strtoul(v, nullptr, 10));
    } else if (a == "--fault-bits") {
      opt.native_fault_bits = static_cast<uint32_t>(std::strtoul(v, nullptr, 0));
    } else if (a == "--pause-after") {
      pause_after = std::atof(v);
    } else if (a == "--pause-for") {
      pause_for = std::atof(v);
    } else if (a == "--stats-json") {
      stats_path = v;
    } else {
      return usage(("unknown option " + a).c_str());
    }
  }
  if (config_path.empty()) return usage("--config is required");
  auto cfg = drift::config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "drift-ddspeer: %s\n", cfg.error().c_str());
    return 1;
  }
  auto peer = drift::hal::DdsPeer::create(cfg.value(), opt);
  if (!peer) {
    std::fprintf(stderr, "drift-ddspeer: %s\n", peer.error().c_str());
    return 1;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::signal(SIGUSR1, onSignal);
  std::signal(SIGUSR2, onSignal);

  auto& p = *peer.value();
  std::atomic<bool> stop{false};  // relaxed: stop request for the peer loop
  std::thread loop([&] { p.run(stop); });
  const auto t0 = std::chrono::steady_clock::now();
  bool paused = false, resumed = false;
  const drift::hal::RobotState q0 = p.truth();
  drift::hal::RobotState at_resume{};
  double max_excursion = 0.0;
  std::fprintf(stderr, "drift-ddspeer: %s robot with %zu joints at %.0f Hz\n",
               drift::hal::toString(cfg->hal.dds->profile), cfg->robot.joints.size(), p.motorHz());
  while (!g_stop.load(std::memory_order_relaxed)) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (duration > 0.0 && t >= duration) break;
    if (pause_after >= 0.0 && !paused && t >= pause_after) {
      p.setPublishing(false);
      paused = true;
      std::fprintf(stderr, "drift-ddspeer: state publishing paused at %.2f s\n", t);
    }
    if (paused && !resumed && t >= pause_after + pause_for) {
      p.setPublishing(true);
      resumed = true;
      at_resume = p.truth();
      std::fprintf(stderr, "drift-ddspeer: state publishing resumed at %.2f s\n", t);
    }
    const drift::hal::RobotState now = p.truth();
    for (uint32_t i = 0; i < now.joints; ++i) {
      max_excursion = std::max(max_excursion, std::abs(now.position[i] - q0.position[i]));
    }
    const int req = g_publish.exchange(-1, std::memory_order_relaxed);
    if (req >= 0) p.setPublishing(req == 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  stop.store(true, std::memory_order_relaxed);
  loop.join();
  const auto c = p.counters();
  const auto s = p.truth();
  std::fprintf(stderr,
               "drift-ddspeer: commands %llu foreign %llu bad %llu states %llu injected %llu\n",
               static_cast<unsigned long long>(c.commands),
               static_cast<unsigned long long>(c.foreign_commands),
               static_cast<unsigned long long>(c.bad_commands),
               static_cast<unsigned long long>(c.states_published),
               static_cast<unsigned long long>(c.injected));
  if (!stats_path.empty()) {
    std::ofstream out(stats_path);
    out << "{\"commands\": " << c.commands << ", \"foreign_commands\": " << c.foreign_commands
        << ", \"bad_commands\": " << c.bad_commands
        << ", \"states_published\": " << c.states_published << ", \"injected\": " << c.injected
        << ", \"second_publisher_writes\": " << c.second_publisher_writes
        << ", \"max_excursion\": " << max_excursion << ", \"position\": [";
    for (uint32_t i = 0; i < s.joints; ++i)
      out << (i ? ", " : "") << s.position[i];
    out << "], \"position_at_resume\": [";
    for (uint32_t i = 0; i < at_resume.joints; ++i)
      out << (i ? ", " : "") << at_resume.position[i];
    out << "]}\n";
  }
  return 0;
}
