#pragma once
// Deterministic in-process rig for the CAN HAL: mock buses listening on UNIX paths (the HAL opens
// them as "mock:<path>" like any interface), simulated motors on each bus, one ManualClock for
// everything, and a tick() that runs read() -> write() -> deliver frames -> advance the clock.
// Nothing here depends on wall-clock speed, so counts and timeouts are exact.

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "comms/can/frame.hpp"
#include "comms/can/mit_codec.hpp"
#include "comms/can/mock_bus.hpp"
#include "config/config.hpp"
#include "hal/can/can_hal.hpp"
#include "hal/can/sim_motors.hpp"

namespace drift::test {

inline std::string canTmp(const std::string& tag) {
  static int n = 0;
  return "/tmp/drift-canhal-" + std::to_string(::getpid()) + "-" + std::to_string(++n) + "-" + tag;
}

inline void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) {
    s.replace(p, from.size(), to);
  }
}

inline std::string sourcePath(const std::string& rel) {
  const char* dir = std::getenv("DRIFT_SOURCE_DIR");
#ifdef DRIFT_TEST_SOURCE_DIR
  if (dir == nullptr) dir = DRIFT_TEST_SOURCE_DIR;
#endif
  return std::string(dir != nullptr ? dir : ".") + "/" + rel;
}

inline std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The example config/can-mit.yaml with its bus paths made unique and optional edits of hal.can.
inline std::string mitYaml(const std::string& can_extra = "",
                           const std::string& j7_model = "ak70-10") {
  std::string y = readFile(sourcePath("config/can-mit.yaml"));
  replaceAll(y, "/tmp/drift-can-mit-bus0.sock", canTmp("bus0.sock"));
  replaceAll(y, "/tmp/drift-can-mit-bus1.sock", canTmp("bus1.sock"));
  replaceAll(y, "model: ak70-10}\n\npolicy", "model: " + j7_model + "}\n\npolicy");
  replaceAll(y, "    reply_timeout_ms: 20 ", can_extra + "    reply_timeout_ms: 20 ");
  return y;
}

class CanRig {
 public:
  explicit CanRig(const std::string& yaml, const std::string& name = "can-mit.yaml") {
    auto c = config::parseConfig(yaml, sourcePath("config/" + name));
    if (!c) {
      error = c.error();
      return;
    }
    cfg = c.value();
    can = *cfg.hal.can;
    for (uint32_t b = 0; b < can.buses.size(); ++b) {
      auto bus = std::make_unique<comms::can::MockBus>(can.buses[b].name, clock);
      auto r = bus->listen(can.buses[b].interface.substr(5));
      if (!r) error = r.error();
      auto ep = bus->attach("sim");
      banks.push_back(std::make_unique<hal::SimMotorBank>(cfg, can, b, std::move(ep.value()), clock,
                                                          bus.get()));
      buses.push_back(std::move(bus));
    }
    hal = std::make_unique<hal::CanHal>(cfg, can, clock);
    hal->setIdleHook([this] {
      pump();
      clock.advance(250'000);
    });
    hal->setLogSink([this](const std::string& l) {
      std::lock_guard<std::mutex> lk(mu);
      lines.push_back(l);
    });
    period_ns = cfg.rates.tickPeriodNs();
  }

  // The HAL's destructor may still log (deactivate): it must go before the sink's members.
  ~CanRig() { hal.reset(); }
  CanRig(const CanRig&) = delete;
  CanRig& operator=(const CanRig&) = delete;

  void pump() {
    for (auto& b : buses)
      b->pump(0);
    for (auto& k : banks)
      k->service();
    for (auto& b : buses)
      b->pump(0);
  }

  Result<void> start() {
    if (auto r = hal->configure(); !r) return r;
    if (auto r = hal->activate(); !r) return r;
    for (auto& k : banks)
      k->setEpoch(clock.nowNs());
    cmd.joints = static_cast<uint32_t>(cfg.robot.joints.size());
    for (uint32_t i = 0; i < cmd.joints; ++i) {
      cmd.kp[i] = cfg.robot.joints[i].kp;
      cmd.kd[i] = cfg.robot.joints[i].kd;
    }
    return {};
  }

  // One executor tick: read, command (set by the caller in `cmd`), write, deliver, advance time.
  hal::HalStatus tick() {
    last_read = hal->read(state);
    last_write = hal->write(cmd);
    pump();
    clock.advance(period_ns);
    return last_read;
  }

  hal::SimMotorBank& bankOf(uint32_t joint) {
    for (auto& k : banks) {
      if (k->has(joint)) return *k;
    }
    return *banks.front();
  }
  uint32_t jointIndex(const std::string& name) const {
    for (uint32_t i = 0; i < cfg.robot.joints.size(); ++i) {
      if (cfg.robot.joints[i].name == name) return i;
    }
    return 0;
  }
  std::vector<std::string> logLines() {
    hal->flushLog();
    std::lock_guard<std::mutex> lk(mu);
    return lines;
  }
  // The number of log lines containing every one of `parts`.
  size_t countLines(const std::vector<std::string>& parts) {
    size_t n = 0;
    for (const auto& l : logLines()) {
      bool all = true;
      for (const auto& p : parts)
        all = all && l.find(p) != std::string::npos;
      n += all ? 1 : 0;
    }
    return n;
  }

  std::string error;
  config::Config cfg;
  hal::CanHalConfig can;
  comms::can::ManualClock clock;
  std::vector<std::unique_ptr<comms::can::MockBus>> buses;
  std::vector<std::unique_ptr<hal::SimMotorBank>> banks;
  std::unique_ptr<hal::CanHal> hal;
  hal::RobotState state{};
  hal::Command cmd{};
  hal::HalStatus last_read = hal::HalStatus::kOk;
  hal::HalStatus last_write = hal::HalStatus::kOk;
  int64_t period_ns = 2'000'000;
  std::mutex mu;
  std::vector<std::string> lines;
};

}  // namespace drift::test
