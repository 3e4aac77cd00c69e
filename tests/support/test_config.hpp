#pragma once
// Small helpers shared by the tests: a compact valid config, paths, unique shm names.

#include <unistd.h>

#include <cstdlib>
#include <string>

#include "config/config.hpp"

namespace drift::test {

inline std::string sourceDir() {
  const char* s = std::getenv("DRIFT_SOURCE_DIR");
#ifdef DRIFT_TEST_SOURCE_DIR
  if (s == nullptr) return DRIFT_TEST_SOURCE_DIR;
#endif
  return s != nullptr ? s : ".";
}
inline std::string binaryDir() {
  const char* s = std::getenv("DRIFT_BINARY_DIR");
#ifdef DRIFT_TEST_BINARY_DIR
  if (s == nullptr) return DRIFT_TEST_BINARY_DIR;
#endif
  return s != nullptr ? s : ".";
}
inline std::string uniqueShmName(const std::string& tag) {
  static int counter = 0;
  return "/drift-test-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(++counter);
}

// A 3-joint robot at 50 Hz actions x 10 ticks, linear interpolation, hold underrun.
inline std::string smallConfigYaml(const std::string& extra_executor = "") {
  return R"(robot:
  name: test3
  joints:
    - {name: a, position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 100.0, kd: 4.0}
    - {name: b, position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 100.0, kd: 4.0}
    - {name: c, position_limits: [-1.0, 1.0], velocity_limit: 1.0, effort_limit: 20.0, kp: 50.0, kd: 2.0}
rates: {action_hz: 50, ticks_per_step: 10}
queue: {shm_name: /drift-test, horizon: 16, capacity: 4}
executor:
  interpolation: linear
  underrun: hold
  overrun_limit: 3
)" + extra_executor +
         R"(
hal:
  type: sim
  sim: {seed: 3, initial_position: [0.0, 0.0, 0.0]}
policy: {source: external}
)";
}

inline config::Config smallConfig(const std::string& extra_executor = "") {
  auto r = config::parseConfig(smallConfigYaml(extra_executor), "test.yaml");
  if (!r) std::abort();
  return r.value();
}

}  // namespace drift::test
