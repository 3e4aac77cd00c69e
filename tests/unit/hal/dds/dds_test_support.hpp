#pragma once
// Shared helpers of the DDS HAL tests: a config generator per profile, an in-process peer
// runner and a tick driver that plays the executor. Every config points Cyclone at the
// loopback-only XML (tests/dds/cyclonedds-loopback.xml); each test uses its own domain id so
// that tests running in parallel never see each other.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "config/config.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/dds/peer/dds_peer.hpp"

namespace drift::hal::test {

inline std::string loopbackXml() {
  return DRIFT_DDS_LOOPBACK_XML;
}

// Also exported for anything that creates a default domain (belt and braces).
inline void useLoopbackEnv() {
  setenv("CYCLONEDDS_URI", ("file://" + loopbackXml()).c_str(), 1);
}

struct Spec {
  std::string profile = "drift_native";
  uint32_t domain = 1;
  std::vector<std::string> names = {"j0", "j1", "j2"};
  double state_timeout_ms = 250.0;  // generous: a loaded CI machine stalls threads
  std::string extra;                // more lines under hal.dds, each indented by 4 spaces
};

inline std::string makeYaml(const Spec& s) {
  std::ostringstream y;
  y << "robot:\n  name: dds-test\n  joints:\n";
  for (const auto& n : s.names) {
    y << "    - {name: " << n << ", position_limits: [-2.0, 2.0], velocity_limit: 5.0, "
      << "effort_limit: 50.0, kp: 60.0, kd: 2.0}\n";
  }
  y << "rates: {action_hz: 50, ticks_per_step: 10}\n";
  y << "queue: {shm_name: /drift-dds-test-" << s.domain << ", horizon: 20}\n";
  y << "hal:\n  type: dds\n  sim:\n    inertia: 0.02\n    damping: 0.05\n    initial_position: [";
  for (size_t i = 0; i < s.names.size(); ++i) {
    y << (i ? ", " : "") << 0.1 * static_cast<double>(i % 9 + 1);
  }
  y << "]\n  dds:\n    profile: " << s.profile << "\n    domain_id: " << s.domain
    << "\n    cyclonedds_config: " << loopbackXml()
    << "\n    state_timeout_ms: " << s.state_timeout_ms << "\n    activate_timeout_s: 20\n"
    << s.extra;
  y << "policy: {source: trajectory, trajectory: {file: unused.csv}}\n";
  return y.str();
}

inline config::Config makeConfig(const Spec& s) {
  auto c = config::parseConfig(makeYaml(s), "/tmp/dds-test.yaml");
  if (!c) throw std::runtime_error(c.error());
  return c.value();
}

// The typed hal.dds of a parsed config (config::loadConfig() parsed and checked it).
inline Result<DdsHalConfig> ddsSection(const config::Config& cfg) {
  if (!cfg.hal.dds) return makeError(cfg.file + ": no hal.dds section");
  return *cfg.hal.dds;
}

inline std::unique_ptr<DdsHal> makeHal(const config::Config& cfg) {
  auto d = ddsSection(cfg);
  if (!d) throw std::runtime_error(d.error());
  return std::make_unique<DdsHal>(d.value(), cfg.robot);
}

// Runs a DdsPeer on its own thread for the lifetime of the object.
class PeerRunner {
 public:
  PeerRunner(const config::Config& cfg, const PeerOptions& opt) {
    auto p = DdsPeer::create(cfg, opt);
    if (!p) throw std::runtime_error(p.error());
    peer_ = std::move(p.value());
    thread_ = std::thread([this] { peer_->run(stop_); });
  }
  ~PeerRunner() { stop(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  DdsPeer& peer() { return *peer_; }

 private:
  std::unique_ptr<DdsPeer> peer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct DriveStats {
  uint64_t ok = 0, no_data = 0, stale = 0, error = 0, fault = 0;
  RobotState last{};
};

// Plays the executor: every ~2 ms read() then write() a position command to target(t), reached
// by a 0.5 s ramp from the first measured position (the HAL withholds a first command that
// would step away from the measured pose, as the executor never sends one).
inline DriveStats drive(DdsHal& hal, const config::Config& cfg, double seconds,
                        const std::function<double(uint32_t, double)>& target,
                        const std::function<bool(const DriveStats&)>& until = nullptr) {
  DriveStats st;
  const uint32_t n = static_cast<uint32_t>(cfg.robot.joints.size());
  Command cmd{};
  cmd.joints = n;
  cmd.mode = CommandMode::kPosition;
  for (uint32_t i = 0; i < n; ++i) {
    cmd.kp[i] = cfg.robot.joints[i].kp;
    cmd.kd[i] = cfg.robot.joints[i].kd;
  }
  const auto t0 = std::chrono::steady_clock::now();
  bool have_start = false;
  double t_start = 0.0;
  RobotState start{};
  for (;;) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t > seconds) break;
    RobotState s{};
    switch (hal.read(s)) {
      case HalStatus::kOk:
        ++st.ok;
        st.last = s;
        break;
      case HalStatus::kNoData:
        ++st.no_data;
        break;
      case HalStatus::kStale:
        ++st.stale;
        break;
      case HalStatus::kError:
        ++st.error;
        break;
      case HalStatus::kFault:
        ++st.fault;
        st.last = s;
        break;
    }
    if (!have_start && st.ok + st.fault > 0) {
      have_start = true;
      start = st.last;
      t_start = t;
    }
    const double a = have_start ? std::min(1.0, (t - t_start) / 0.5) : 0.0;
    for (uint32_t i = 0; i < n; ++i)
      cmd.position[i] = start.position[i] + a * (target(i, t) - start.position[i]);
    if (have_start && hal.write(cmd) != HalStatus::kOk) ++st.error;
    if (until && until(st)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return st;
}

// Waits (generously) for a condition; returns whether it became true.
inline bool waitFor(const std::function<bool()>& cond, double seconds = 20.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return cond();
}

}  // namespace drift::hal::test
