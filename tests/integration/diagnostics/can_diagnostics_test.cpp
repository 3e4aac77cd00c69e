// /diagnostics with the CAN HAL: a real driftd on seven simulated MIT motors (drift-canmotors,
// mock buses over UNIX sockets) publishes telemetry.dds like with any other HAL; when motor j1
// stops answering (the motors process goes silent on the wire), the HAL's entry goes ERROR
// with the latched HAL fault, read by the subscriber built from the standard .msg definitions.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

#include "tests/integration/diagnostics/ros2_reader.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift::ops_test {
namespace {

constexpr uint32_t kDomain = 165;  // this test's own domain

std::string tmp(const std::string& name) {
  return "/tmp/drift-candiag-" + std::to_string(getpid()) + "-" + name;
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
    s.replace(p, from.size(), to);
}

TEST(CanDiagnostics, TheHalEntryTurnsErrorWhenAMotorFallsSilent) {
  Subscriber sub(kDomain);
  ASSERT_TRUE(sub.ok());
  const dds_entity_t diag =
      sub.reader(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics");
  ASSERT_GT(diag, 0);

  std::string y = test::readFile(test::sourceDir() + "/config/can-mit.yaml");
  replaceAll(y, "/tmp/drift-can-mit-bus0.sock", tmp("bus0.sock"));
  replaceAll(y, "/tmp/drift-can-mit-bus1.sock", tmp("bus1.sock"));
  replaceAll(y, "reply_timeout_ms: 20", "reply_timeout_ms: 150");  // a loaded CI machine
  replaceAll(y, "file: trajectories/", "file: " + test::sourceDir() + "/config/trajectories/");
  replaceAll(
      y, "telemetry:\n  status_period_s: 1.0\n",
      "telemetry:\n  status_period_s: 1.0\n  dds:\n    domain_id: " + std::to_string(kDomain) +
          "\n    cyclonedds_config: " DRIFT_DDS_LOOPBACK_XML "\n    rate_hz: 50\n");
  const std::string cfg = tmp("driftd.yaml");
  std::ofstream(cfg) << y;
  const std::string ready = tmp("ready");
  ::unlink(ready.c_str());
  test::Child motors({test::binaryDir() + "/hal/drift-canmotors", "--config", cfg, "--fault",
                      "silent:j1:2.5", "--ready-file", ready},
                     tmp("motors.log"));
  ASSERT_GT(motors.pid(), 0);
  ASSERT_TRUE(waitFor([&] { return ::access(ready.c_str(), F_OK) == 0; }, 60.0)) << motors.output();
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg, "--duration", "30",
                 "--shm-name", test::uniqueShmName("candiag"), "--no-status"},
                tmp("driftd.log"));
  ASSERT_GT(d.pid(), 0);

  Array ok;
  ASSERT_TRUE(takeArray(
      diag,
      [](const Array& a) {
        const Entry* x = a.find("driftd: executor");
        return x != nullptr && x->kv.count("lifecycle") != 0 && x->kv.at("lifecycle") == "active";
      },
      &ok))
      << d.output();
  const Entry* hal = ok.find("driftd: hal");
  ASSERT_NE(hal, nullptr);
  EXPECT_EQ(hal->level, 0);
  EXPECT_EQ(hal->kv.at("hal"), "can");
  EXPECT_EQ(ok.frame_id, "can-arm-7dof");

  Array err;
  ASSERT_TRUE(takeArray(
      diag,
      [](const Array& a) {
        const Entry* h = a.find("driftd: hal");
        return h != nullptr && h->level == 2;
      },
      &err))
      << d.output();
  const Entry* h = err.find("driftd: hal");
  const Entry* x = err.find("driftd: executor");
  ASSERT_NE(h, nullptr);
  ASSERT_NE(x, nullptr);
  EXPECT_EQ(h->message, "fault latched: hal_fault");
  EXPECT_EQ(x->level, 2);
  EXPECT_EQ(x->kv.at("fault"), "hal_fault");

  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(120), 3) << d.output();
  motors.signal(SIGTERM);
  motors.wait(60);
  for (const char* f :
       {"bus0.sock", "bus1.sock", "driftd.yaml", "ready", "motors.log", "driftd.log"})
    ::unlink(tmp(f).c_str());
}

}  // namespace
}  // namespace drift::ops_test
