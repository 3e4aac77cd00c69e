// drift-canmotors: simulated CAN motors on mock buses, for running driftd as a real process
// without hardware.
//
//   drift-canmotors --config robot.yaml [--log frames.log] [--fault SPEC]... [--duration S]
//                   [--ready-file PATH] [--report FILE] [--watchdog-ms MS]
//
// For every bus of hal.can whose interface is "mock:<path>" it runs a mock bus broker listening
// on <path> and the simulated motors of that bus (MIT motors, CiA 402 drives) with the joint
// dynamics of hal.sim. driftd started with the same config connects to the brokers like to real
// interfaces. --log writes every frame on every bus in candump -L format. Fault times count
// from the first command frame on any bus. Prints "drift-canmotors: ready" when listening.
#include <poll.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "base/cli.hpp"
#include "comms/can/mock_bus.hpp"
#include "config/config.hpp"
#include "hal/can/can_hal_config.hpp"
#include "hal/can/sim_motors.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) {
  g_stop = 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace drift;
  namespace cc = drift::comms::can;
  std::string config_path, log_path, ready_file, report_path;
  std::vector<std::string> fault_specs;
  double duration = 0.0, watchdog_ms = 25.0;
  CLI::App cli("drift-canmotors: simulated CAN motors on mock buses", "drift-canmotors");
  // An option given twice takes its last value (--fault collects every occurrence).
  cli.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cli.add_option("--config", config_path, "the robot's configuration (YAML), as driftd's")
      ->required()
      ->option_text("FILE");
  cli.add_option("--log", log_path, "every frame on every bus, candump -L format")
      ->option_text("FILE");
  cli.add_option("--fault", fault_specs, "kind:target:at_s[:duration_s[:param]], repeatable")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->option_text("SPEC");
  cli.add_option("--duration", duration, "run this long (default: until SIGTERM)")
      ->option_text("S");
  cli.add_option("--ready-file", ready_file, "written once every broker listens")
      ->option_text("PATH");
  cli.add_option("--report", report_path, "JSON report at exit")->option_text("FILE");
  cli.add_option("--watchdog-ms", watchdog_ms, "the motors' command watchdog (default 25)")
      ->option_text("MS");
  if (const auto rc = drift::base::parseCommandLine(cli, argc, argv, "drift-canmotors")) return *rc;

  auto cfg = config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "drift-canmotors: %s\n", cfg.error().c_str());
    return 1;
  }
  // hal.can is parsed whenever it is present, even when hal.type selects another HAL, so that
  // one file can describe both sides.
  if (!cfg->hal.can) {
    std::fprintf(stderr, "drift-canmotors: %s has no hal.can section\n", cfg->file.c_str());
    return 1;
  }
  const hal::CanHalConfig* can = &*cfg->hal.can;
  std::unique_ptr<cc::FrameLog> log;
  if (!log_path.empty()) {
    auto l = cc::FrameLog::open(log_path, 1 << 16);
    if (!l) {
      std::fprintf(stderr, "drift-canmotors: %s\n", l.error().c_str());
      return 1;
    }
    log = std::move(l.value());
  }
  const cc::Clock& clock = cc::monotonicClock();
  std::vector<std::unique_ptr<cc::MockBus>> buses;
  std::vector<std::unique_ptr<hal::SimMotorBank>> banks;
  for (uint32_t b = 0; b < can->buses.size(); ++b) {
    const auto& bc = can->buses[b];
    if (bc.interface.rfind("mock:", 0) != 0) {
      std::fprintf(stderr,
                   "drift-canmotors: bus '%s' uses interface '%s'; only mock:<path> buses "
                   "can be simulated\n",
                   bc.name.c_str(), bc.interface.c_str());
      return 1;
    }
    auto bus = std::make_unique<cc::MockBus>(bc.name, clock);
    if (auto r = bus->listen(bc.interface.substr(5)); !r) {
      std::fprintf(stderr, "drift-canmotors: %s\n", r.error().c_str());
      return 1;
    }
    if (log) bus->setLog(log.get());
    auto ep = bus->attach("sim-" + bc.name);
    if (!ep) {
      std::fprintf(stderr, "drift-canmotors: %s\n", ep.error().c_str());
      return 1;
    }
    auto bank = std::make_unique<hal::SimMotorBank>(cfg.value(), *can, b, std::move(ep.value()),
                                                    clock, bus.get());
    bank->setWatchdog(watchdog_ms * 1e-3);
    buses.push_back(std::move(bus));
    banks.push_back(std::move(bank));
  }
  for (const auto& spec : fault_specs) {
    auto f = hal::parseSimFault(spec);
    if (!f) {
      std::fprintf(stderr, "drift-canmotors: %s\n", f.error().c_str());
      return 2;
    }
    bool placed = false;
    for (uint32_t b = 0; b < can->buses.size(); ++b) {
      const bool here =
          hal::isBusFault(f->kind)
              ? f->target == can->buses[b].name
              : std::any_of(can->motors.begin(), can->motors.end(),
                            [&](const auto& m) { return m.bus == b && m.joint == f->target; });
      if (here) {
        banks[b]->addFault(f.value());
        placed = true;
      }
    }
    if (!placed) {
      std::fprintf(stderr, "drift-canmotors: fault '%s': no %s named '%s'\n", spec.c_str(),
                   hal::isBusFault(f->kind) ? "bus" : "motor joint", f->target.c_str());
      return 2;
    }
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::signal(SIGPIPE, SIG_IGN);
  if (!ready_file.empty()) std::ofstream(ready_file) << "ready\n";
  std::printf("drift-canmotors: ready (%zu buses, %zu motors)\n", buses.size(), can->motors.size());
  std::fflush(stdout);

  const int64_t start = clock.nowNs();
  int64_t epoch = -1;
  std::vector<pollfd> pfds;
  while (g_stop == 0 &&
         (duration <= 0.0 || clock.nowNs() - start < static_cast<int64_t>(duration * 1e9))) {
    pfds.clear();
    for (auto& bus : buses)
      bus->appendPollFds(pfds);
    for (auto& bank : banks)
      pfds.push_back({bank->fd(), POLLIN, 0});
    ::poll(pfds.data(), pfds.size(), 1);
    for (auto& bus : buses)
      bus->pump(0);
    for (auto& bank : banks)
      bank->service();
    for (auto& bus : buses)
      bus->pump(0);
    if (epoch < 0) {
      for (auto& bank : banks) {
        if (bank->firstCommandNs() >= 0)
          epoch = epoch < 0 ? bank->firstCommandNs() : std::min(epoch, bank->firstCommandNs());
      }
      if (epoch >= 0) {
        for (auto& bank : banks)
          bank->setEpoch(epoch);
      }
    }
  }
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << "{\n  \"buses\": [";
    for (size_t b = 0; b < buses.size(); ++b) {
      out << (b ? ", " : "") << "{\"name\": \"" << buses[b]->name()
          << "\", \"forwarded\": " << buses[b]->forwarded()
          << ", \"dropped_full\": " << buses[b]->droppedFull()
          << ", \"dropped_bus_off\": " << buses[b]->droppedBusOff() << "}";
    }
    out << "],\n  \"motors\": [";
    bool first = true;
    for (const auto& m : can->motors) {
      const auto& bank = *banks[m.bus];
      const auto& st = bank.stats(m.joint_index);
      out << (first ? "" : ",") << "\n    {\"joint\": \"" << m.joint
          << "\", \"commands\": " << st.commands << ", \"replies\": " << st.replies
          << ", \"replies_dropped\": " << st.replies_dropped
          << ", \"watchdog_trips\": " << st.watchdog_trips
          << ", \"startup_watchdog_trips\": " << st.startup_watchdog_trips
          << ", \"limp\": " << (bank.limp(m.joint_index) ? "true" : "false")
          << ", \"position\": " << bank.truth(m.joint_index).position << "}";
      first = false;
    }
    out << "\n  ]\n}\n";
  }
  buses.clear();  // stop forwarding before the log closes
  if (log) log->flush();
  return 0;
}
