// drift-ddspeer: plays the robot of a DdsHal profile on DDS (see docs/dds.md).
//
//   drift-ddspeer --config FILE [--duration S] [--echo] [--keep-name-order]
//                 [--fault none|bad-crc|bad-header|wrong-size|nan|clock-jump] [--fault-every N]
//                 [--second-publisher] [--fault-bits N] [--pause-after S --pause-for S]
//                 [--fault-joint I] [--fault-after S] [--fault-for S] [--extra-joint NAME]...
//                 [--drop-joint NAME]...
//                 [--zero-pose] [--record-commands N] [--stats-json FILE]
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

#include "base/cli.hpp"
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

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, stats_path;
  double duration = 0.0, pause_after = -1.0, pause_for = 0.0;
  drift::hal::PeerOptions opt;
  std::string fault, fault_every, fault_bits;
  CLI::App cli("drift-ddspeer: plays the robot of a DdsHal profile on DDS", "drift-ddspeer");
  // An option given twice takes its last value.
  cli.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cli.add_option("--config", config_path, "the same YAML as driftd's")
      ->required()
      ->option_text("FILE");
  cli.add_option("--duration", duration, "run this long (default: until SIGTERM)")
      ->option_text("S");
  cli.add_flag_callback(
      "--echo", [&] { opt.echo = true; }, "echo commands as state");
  cli.add_flag_callback(
      "--keep-name-order", [&] { opt.reverse_names = false; },
      "publish joints in the config's order (default: reversed)");
  cli.add_flag_callback(
      "--second-publisher", [&] { opt.second_publisher = true; },
      "a second writer on the state topic");
  cli.add_option("--fault", fault, "none|bad-crc|bad-header|wrong-size|nan|clock-jump")
      ->option_text("KIND");
  // Kept as text and read with strtoul as before (--fault-bits takes 0x.. and 0.. too).
  cli.add_option("--fault-every", fault_every, "inject the fault every N-th state")
      ->option_text("N");
  cli.add_option("--fault-bits", fault_bits, "native fault bits in every state")->option_text("N");
  cli.add_option("--pause-after", pause_after, "stop publishing state after S seconds")
      ->option_text("S");
  cli.add_option("--pause-for", pause_for, "resume S seconds later")->option_text("S");
  cli.add_option("--stats-json", stats_path, "counters at exit")->option_text("FILE");
  cli.add_option("--fault-joint", opt.fault_joint, "robot joint (config order) of value faults")
      ->option_text("I");
  cli.add_option("--fault-after", opt.fault_after_s,
                 "inject from S seconds after the first command")
      ->option_text("S");
  cli.add_option("--fault-for", opt.fault_for_s,
                 "end the fault S seconds after it started (then plausible states again)")
      ->option_text("S");
  cli.add_option("--extra-joint", opt.extra_joints,
                 "ros2_control: also publish this joint (position 0, NaN effort)")
      ->option_text("NAME")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cli.add_option("--drop-joint", opt.drop_joints, "ros2_control: leave this robot joint out")
      ->option_text("NAME")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  bool zero_pose = false;
  cli.add_flag("--zero-pose", zero_pose, "start at position 0 (a robot restarted at its zero)");
  cli.add_option("--record-commands", opt.record_commands,
                 "record how far the first N position commands are from the pose")
      ->option_text("N");
  if (const auto rc = drift::base::parseCommandLine(cli, argc, argv, "drift-ddspeer")) return *rc;
  if (!fault.empty()) {
    auto f = drift::hal::parsePeerFault(fault);
    if (!f) {
      std::fprintf(stderr, "drift-ddspeer: %s\n", f.error().c_str());
      return 2;
    }
    opt.fault = f.value();
  }
  if (!fault_every.empty()) {
    opt.fault_every = static_cast<uint32_t>(std::strtoul(fault_every.c_str(), nullptr, 10));
  }
  if (!fault_bits.empty()) {
    opt.native_fault_bits = static_cast<uint32_t>(std::strtoul(fault_bits.c_str(), nullptr, 0));
  }
  auto cfg = drift::config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "drift-ddspeer: %s\n", cfg.error().c_str());
    return 1;
  }
  if (zero_pose) cfg.value().hal.sim.initial_position.assign(cfg->robot.joints.size(), 0.0);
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
        << ", \"recorded_commands\": " << c.recorded_commands
        << ", \"first_commands_max_offset\": " << c.first_commands_max_offset
        << ", \"after_fault_commands\": " << c.after_fault_commands
        << ", \"after_fault_max_offset\": " << c.after_fault_max_offset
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
