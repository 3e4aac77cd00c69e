// The keep-alive between the end of CAN bring-up and the executor's first tick, through the mock
// bus from another process: drift-canmotors simulates the 7 MIT motors of config/can-mit.yaml
// with a firmware command watchdog; this process runs the CanHal and stretches the start-up gap
// (what a loaded machine does to driftd between activate() and the first RT tick) by sleeping
// between activate() and the first write().
//
// Timing: the gap (600 ms) is three times the motors' watchdog (200 ms, --watchdog-ms), and
// the keep-alive period is 2 ms, so the keep-alive thread would have to be starved for 200 ms
// to let a watchdog trip, while without it every motor trips in the gap.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include "hal/can/can_hal.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift {
namespace {

std::string tmp(const std::string& name) {
  return "/tmp/drift-cankeep-" + std::to_string(getpid()) + "-" + name;
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) {
    s.replace(p, from.size(), to);
  }
}

// Sum of `"key": N` over the motors of drift-canmotors' report.
uint64_t sumField(const std::string& json, const std::string& key) {
  uint64_t sum = 0;
  const std::string k = "\"" + key + "\": ";
  for (size_t p = json.find(k); p != std::string::npos; p = json.find(k, p + 1)) {
    sum += std::stoull(json.substr(p + k.size()));
  }
  return sum;
}

struct StartUp {
  uint64_t startup_trips = 0;   // motor watchdog trips before the first stiff command
  uint64_t motor_commands = 0;  // MIT command frames the motors received
  uint64_t keepalive = 0;       // HAL keepalive_frames
  uint64_t hal_commands = 0;    // HAL commands (RT writes)
  uint64_t faults = 0;
  std::string log;
};

// `keepalive` is the hal.can.keepalive_ms line ("" = the default).
StartUp startWithGap(const std::string& tag, const std::string& keepalive, int gap_ms) {
  StartUp out;
  std::string y = test::readFile(test::sourceDir() + "/config/can-mit.yaml");
  replaceAll(y, "/tmp/drift-can-mit-bus0.sock", tmp(tag + "-bus0.sock"));
  replaceAll(y, "/tmp/drift-can-mit-bus1.sock", tmp(tag + "-bus1.sock"));
  replaceAll(y, "reply_timeout_ms: 20", keepalive + "reply_timeout_ms: 150");
  replaceAll(y, "file: trajectories/", "file: " + test::sourceDir() + "/config/trajectories/");
  const std::string cfg_path = tmp(tag + ".yaml");
  std::ofstream(cfg_path) << y;
  auto cfg = config::loadConfig(cfg_path);
  EXPECT_TRUE(cfg) << cfg.error();
  if (!cfg) return out;

  const std::string ready = tmp(tag + ".ready");
  const std::string report = tmp(tag + "-motors.json");
  ::unlink(ready.c_str());
  test::Child motors({test::binaryDir() + "/hal/drift-canmotors", "--config", cfg_path, "--report",
                      report, "--ready-file", ready, "--watchdog-ms", "200"},
                     tmp(tag + "-motors.log"));
  EXPECT_GT(motors.pid(), 0);
  for (int i = 0; i < 1500 && ::access(ready.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(::access(ready.c_str(), F_OK), 0) << motors.output();
  {
    hal::CanHal can(cfg.value(), *cfg.value().hal.can);
    std::mutex mu;
    can.setLogSink([&](const std::string& l) {
      std::lock_guard<std::mutex> lk(mu);
      out.log += l + "\n";
    });
    auto r = can.configure();
    EXPECT_TRUE(r) << r.error();
    if (r) r = can.activate();
    EXPECT_TRUE(r) << (r ? "" : r.error()) << motors.output();
    if (r) {
      std::this_thread::sleep_for(std::chrono::milliseconds(gap_ms));
      hal::RobotState st;
      hal::Command cmd;
      const auto& joints = cfg.value().robot.joints;
      cmd.joints = static_cast<uint32_t>(joints.size());
      for (int t = 0; t < 100; ++t) {
        EXPECT_NE(can.read(st), hal::HalStatus::kFault) << "tick " << t << "\n" << out.log;
        if (t == 0) {  // the executor's hold: stiff at the first measured position
          for (uint32_t i = 0; i < cmd.joints; ++i) {
            cmd.position[i] = st.position[i];
            cmd.kp[i] = joints[i].kp;
            cmd.kd[i] = joints[i].kd;
          }
        }
        EXPECT_EQ(can.write(cmd), hal::HalStatus::kOk);
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      out.keepalive = can.counters().keepalive_frames.load();
      out.faults = can.counters().faults.load();
      for (uint32_t i = 0; i < cmd.joints; ++i)
        out.hal_commands += can.counters().motors[i].commands.load();
      EXPECT_TRUE(can.deactivate());
    }
  }
  motors.signal(SIGTERM);
  EXPECT_EQ(motors.wait(60), 0) << motors.output();
  const std::string json = test::readFile(report);
  EXPECT_NE(json.find("startup_watchdog_trips"), std::string::npos) << json;
  out.startup_trips = sumField(json, "startup_watchdog_trips");
  out.motor_commands = sumField(json, "commands");
  for (const char* f : {".yaml", ".ready", "-motors.json", "-motors.log"})
    ::unlink(tmp(tag + f).c_str());
  return out;
}

TEST(CanKeepAlive, MotorsAreFedFromBringUpToALateFirstTickAndNoWatchdogTrips) {
  const StartUp s = startWithGap("on", "", 600);
  EXPECT_EQ(s.startup_trips, 0U) << s.log;
  EXPECT_EQ(s.faults, 0U) << s.log;
  // Whole rounds of 7 frames, at least one per 200 ms of the gap.
  EXPECT_EQ(s.keepalive % 7, 0U);
  EXPECT_GE(s.keepalive, 7U * 3);
  // The motors received every keep-alive frame besides the HAL's own commands.
  EXPECT_GE(s.motor_commands, s.keepalive + s.hal_commands);
  EXPECT_EQ(s.hal_commands, 7U * 100);
}

// The same gap with hal.can.keepalive_ms: 0: every motor goes limp once in the gap (the trip
// the keep-alive prevents, and proof that this rig can see it).
TEST(CanKeepAlive, WithoutTheKeepAliveEveryMotorTripsInTheGap) {
  const StartUp s = startWithGap("off", "keepalive_ms: 0\n    ", 600);
  EXPECT_EQ(s.keepalive, 0U);
  EXPECT_EQ(s.startup_trips, 7U) << s.log;
  EXPECT_EQ(s.faults, 0U) << s.log;  // limp, not silent: the HAL sees no fault (docs/can.md)
}

}  // namespace
}  // namespace drift
