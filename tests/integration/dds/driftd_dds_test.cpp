// driftd with `hal: dds` against drift-ddspeer (separate processes, real Cyclone DDS over the
// loopback-only config), for every wire profile:
//   - it drives the peer through the trajectory source and tracks it;
//   - the peer stops publishing state: the HAL reports stale no earlier than the configured
//     timeout (and promptly after), the executor latches its safe state (hold) and keeps the
//     robot still; the peer comes back: the HAL recovers, the robot stays held (no automatic
//     resumption after a fault; a reset is an operator decision). The recovery is logged once
//     and its counters are live in shm telemetry, read by `driftctl stats --json`;
//   - (CRC profiles) every third state with a bad CRC: dropped, counted live in shm telemetry
//     (driftctl, another process), and the report's counters equal the HAL's own summary;
//   - NaN in an unused state interface is ignored, a second commander latches hal_fault.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "comms/dds/participant.hpp"
#include "comms/dds/qos.hpp"
#include "ros2_msgs.h"
#include "tests/integration/dds/process_support.hpp"
#include "tests/support/process.hpp"

namespace {

using drift::test::counter;
using drift::test::jsonArray;
using drift::test::jsonNumber;
using drift::test::jsonString;
using drift::test::slurp;
using drift::test::spawn;
using drift::test::waitChild;
namespace fs = std::filesystem;

const std::string kBin = DRIFT_BINARY_DIR_STR;
const std::string kXml = DRIFT_DDS_LOOPBACK_XML;

// Polls driftctl (another process) until `pred` holds on its output or driftd exits.
template <class Pred>
std::string pollStats(const std::string& shm, pid_t driftd, Pred pred) {
  return drift::test::pollDriftctlStats(kBin, shm, pred, [driftd] {
    siginfo_t si{};
    return waitid(P_PID, static_cast<id_t>(driftd), &si, WEXITED | WNOHANG | WNOWAIT) == 0 &&
           si.si_pid == 0;
  });
}

using drift::test::halCounter;

size_t occurrences(const std::string& hay, const std::string& needle) {
  size_t n = 0;
  for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1))
    ++n;
  return n;
}

struct Case {
  const char* profile;
  uint32_t domain;
  const char* extra;
  const char* label = nullptr;  // test name when it is not the profile's
};

class DriftdDds : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    setenv("CYCLONEDDS_URI", ("file://" + kXml).c_str(), 1);
    dir_ = fs::temp_directory_path() /
           ("drift-dds-it-" + std::string(GetParam().profile) + "-" +
            std::to_string(GetParam().domain) + "-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    std::ofstream(dir_ / "traj.csv") << "t,hip,knee,ankle\n"
                                        "0.0, 0.10, 0.20, 0.30\n"
                                        "1.0, 0.60, -0.30, 0.80\n"
                                        "2.0, -0.40, 0.50, -0.20\n"
                                        "3.0, 0.10, 0.20, 0.30\n";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  std::string shmName(uint32_t domain_offset) const {
    return "/drift-dds-it-" + std::to_string(GetParam().domain + domain_offset) + "-" +
           std::to_string(getpid());
  }
  fs::path writeConfig(uint32_t domain_offset) {
    const Case& c = GetParam();
    std::ostringstream y;
    y << "robot:\n  name: dds-it\n  joints:\n";
    for (const char* n : {"hip", "knee", "ankle"}) {
      y << "    - {name: " << n << ", position_limits: [-2.0, 2.0], velocity_limit: 4.0, "
        << "acceleration_limit: 40.0, effort_limit: 50.0, kp: 80.0, kd: 2.5}\n";
    }
    y << "rates: {action_hz: 50, ticks_per_step: 10}\n"
      << "rt: {priority: 10, lock_memory: false}\n"
      << "queue: {shm_name: /drift-dds-it-" << c.domain + domain_offset << "-" << getpid()
      << ", horizon: 25}\n"
      << "executor: {fault_state: hold, underrun: decelerate}\n"
      << "hal:\n  type: dds\n"
      << "  sim: {inertia: 0.02, damping: 0.05, initial_position: [0.1, 0.2, 0.3]}\n"
      << "  dds:\n    profile: " << c.profile << "\n    domain_id: " << c.domain + domain_offset
      << "\n    cyclonedds_config: " << kXml << "\n    state_timeout_ms: 300\n"
      << "    activate_timeout_s: 30\n"
      << c.extra
      << "policy:\n  source: trajectory\n  trajectory: {file: traj.csv, loop: true, "
         "approach_time_s: 0.5}\n"
      << "telemetry:\n  dds: {domain_id: " << c.domain + domain_offset
      << ", cyclonedds_config: " << kXml << "}\n";
    const fs::path p = dir_ / ("cfg" + std::to_string(domain_offset) + ".yaml");
    std::ofstream(p) << y.str();
    return p;
  }
  fs::path dir_;
};

TEST_P(DriftdDds, TracksTrajectoryOnThePeer) {
  const fs::path cfg = writeConfig(0);
  const pid_t peer = spawn({kBin + "/hal/dds/drift-ddspeer", "--config", cfg.string(), "--duration",
                            "60", "--stats-json", (dir_ / "peer.json").string()},
                           dir_ / "peer.log");
  const pid_t d = spawn({kBin + "/daemon/driftd", "--config", cfg.string(), "--duration", "4",
                         "--report-json", (dir_ / "report.json").string(), "--no-status"},
                        dir_ / "driftd.log");
  // What `ros2 topic echo /drift/status` sees while driftd runs: the daemon's status over DDS.
  uint64_t status_samples = 0;
  uint64_t last_step = 0;
  std::string fault_reason;
  {
    auto part = drift::comms::dds::Participant::create(
        drift::comms::dds::ParticipantConfig{GetParam().domain, kXml});
    ASSERT_TRUE(part.ok()) << part.error();
    auto topic = part.value()->topic(&drift_msgs_msg_dds__Status__desc, "rt/drift/status");
    ASSERT_TRUE(topic.ok()) << topic.error();
    auto reader = part.value()->reader(
        topic.value(), drift::comms::dds::defaultQos(drift::comms::dds::QosProfile::kTelemetry));
    ASSERT_TRUE(reader.ok()) << reader.error();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < until) {
      void* buf[1] = {nullptr};
      dds_sample_info_t info;
      if (dds_take(reader.value().get(), buf, &info, 1, 1) > 0) {
        if (info.valid_data) {
          const auto* st = static_cast<const drift_msgs_msg_dds__Status_*>(buf[0]);
          ++status_samples;
          last_step = st->step;
          fault_reason = st->fault_reason;
        }
        dds_return_loan(reader.value().get(), buf, 1);
        continue;
      }
      if (status_samples >= 20) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  EXPECT_GE(status_samples, 20U);
  EXPECT_GT(last_step, 0U);
  EXPECT_EQ(fault_reason, "none");
  const int drc = waitChild(d, 120);
  kill(peer, SIGTERM);
  waitChild(peer, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string rep = slurp(dir_ / "report.json");
  ASSERT_EQ(drc, 0) << log;
  EXPECT_EQ(jsonString(rep, "fault"), "none") << rep;
  EXPECT_GT(jsonNumber(rep, "chunks_adopted"), 2.0) << rep;
  EXPECT_GT(jsonNumber(rep, "ticks"), 500.0) << rep;
  // |q - q_cmd| over the whole run, measured by the executor from the DDS state.
  EXPECT_LT(jsonNumber(rep, "max_tracking_error_rad"), 0.15) << rep;
  EXPECT_EQ(counter(log, "stale_events"), 0) << log;
  EXPECT_GT(counter(log, "samples_accepted"), 300) << log;
  EXPECT_EQ(counter(log, "bad_crc") + counter(log, "nan") + counter(log, "wrong_size"), 0) << log;
  const std::string ps = slurp(dir_ / "peer.json");
  EXPECT_GT(jsonNumber(ps, "commands"), 300.0) << ps;
  EXPECT_EQ(jsonNumber(ps, "foreign_commands"), 0.0) << ps;
  // The peer really moved along the path (it starts at 0.1, 0.2, 0.3).
  EXPECT_GT(jsonNumber(ps, "max_excursion"), 0.2) << ps;
}

TEST_P(DriftdDds, PeerDisappearsSafeStateThenComesBack) {
  const fs::path cfg = writeConfig(1);
  const pid_t peer = spawn(
      {kBin + "/hal/dds/drift-ddspeer", "--config", cfg.string(), "--duration", "60",
       "--pause-after", "3.0", "--pause-for", "1.5", "--stats-json", (dir_ / "peer.json").string()},
      dir_ / "peer.log");
  const pid_t d = spawn({kBin + "/daemon/driftd", "--config", cfg.string(), "--duration", "7",
                         "--report-json", (dir_ / "report.json").string(), "--no-status"},
                        dir_ / "driftd.log");
  // Live, from another process: the stale episode and then the recovery.
  const std::string live = pollStats(
      shmName(1), d, [](const std::string& j) { return halCounter(j, "dds.recoveries") >= 1; });
  waitChild(d, 120);
  kill(peer, SIGTERM);
  waitChild(peer, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string rep = slurp(dir_ / "report.json");
  ASSERT_FALSE(rep.empty()) << log;
  EXPECT_EQ(halCounter(live, "dds.stale_events"), 1) << live;
  EXPECT_EQ(halCounter(live, "dds.recoveries"), 1) << live;
  EXPECT_EQ(jsonString(live, "hal"), std::string("dds/") + GetParam().profile) << live;
  EXPECT_EQ(halCounter(rep, "dds.stale_events"), 1) << rep;
  EXPECT_EQ(halCounter(rep, "dds.recoveries"), 1) << rep;
  // The recovery is logged once, by the HAL (dds.recoveries is not also logged by driftd).
  EXPECT_EQ(occurrences(log, "' is back (recovery 1)"), 1U) << log;
  EXPECT_EQ(occurrences(log, "is back (recovery"), 1U) << log;
  EXPECT_EQ(occurrences(log, "recovered (dds.recoveries"), 0U) << log;
  EXPECT_EQ(jsonString(rep, "fault"), "hal_stale") << rep;
  EXPECT_EQ(counter(log, "stale_events"), 1) << log;
  EXPECT_EQ(counter(log, "recoveries"), 1) << "the peer came back: " << log;
  const long age_us = counter(log, "first_stale_age_us");
  EXPECT_GE(age_us, 300'000) << "stale before the configured timeout: " << log;
  EXPECT_LT(age_us, 300'000 + 2'000'000) << "stale detected far too late: " << log;
  // The robot is held still after the fault, also once its state comes back.
  const std::string ps = slurp(dir_ / "peer.json");
  const auto at_resume = jsonArray(ps, "position_at_resume");
  const auto final_q = jsonArray(ps, "position");
  ASSERT_EQ(at_resume.size(), 3U) << ps;
  ASSERT_EQ(final_q.size(), 3U) << ps;
  for (size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(final_q[i], at_resume[i], 0.02) << "joint " << i;
  EXPECT_GT(jsonNumber(ps, "commands"), 300.0) << ps;
}

TEST_P(DriftdDds, BadStatesDroppedSecondCommanderFaults) {
  const fs::path cfg = writeConfig(2);
  const pid_t peer =
      spawn({kBin + "/hal/dds/drift-ddspeer", "--config", cfg.string(), "--duration", "60",
             "--fault", "nan-effort", "--fault-every", "3", "--second-publisher"},
            dir_ / "peer.log");
  const pid_t d = spawn({kBin + "/daemon/driftd", "--config", cfg.string(), "--duration", "3",
                         "--report-json", (dir_ / "report.json").string(), "--no-status"},
                        dir_ / "driftd.log");
  waitChild(d, 120);
  kill(peer, SIGTERM);
  waitChild(peer, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string rep = slurp(dir_ / "report.json");
  ASSERT_FALSE(rep.empty()) << log;
  // Every third state carries NaN efforts, an interface drift does not use: ignored and
  // counted (a NaN in a used interface is a fault: driftd_dds_safety_test).
  EXPECT_GT(counter(log, "nan_ignored"), 10) << log;
  EXPECT_EQ(counter(log, "nan"), 0) << log;
  EXPECT_EQ(jsonNumber(rep, "nonfinite_blocked"), 0.0) << rep;
  // A second writer on the command topic: counted, reported as a HAL fault (default policy).
  EXPECT_GE(counter(log, "foreign_writer_events"), 1) << log;
  EXPECT_EQ(jsonString(rep, "fault"), "hal_fault") << rep;
}

TEST_P(DriftdDds, BadCrcCountedLiveInTelemetry) {
  if (std::string(GetParam().profile).rfind("unitree", 0) != 0) {
    GTEST_SKIP() << "no CRC in the " << GetParam().profile << " profile";
  }
  const fs::path cfg = writeConfig(3);
  const pid_t peer = spawn(
      {kBin + "/hal/dds/drift-ddspeer", "--config", cfg.string(), "--duration", "60", "--fault",
       "bad-crc", "--fault-every", "3", "--stats-json", (dir_ / "peer.json").string()},
      dir_ / "peer.log");
  const pid_t d = spawn({kBin + "/daemon/driftd", "--config", cfg.string(), "--duration", "3",
                         "--report-json", (dir_ / "report.json").string(), "--no-status"},
                        dir_ / "driftd.log");
  const std::string live = pollStats(
      shmName(3), d, [](const std::string& j) { return halCounter(j, "dds.bad_crc") >= 100; });
  waitChild(d, 120);
  kill(peer, SIGTERM);
  waitChild(peer, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string rep = slurp(dir_ / "report.json");
  ASSERT_FALSE(rep.empty()) << log;
  // Live while driftd ran: the dropped states are counted, and every received state was
  // accepted or dropped for a counted reason (the receive thread bumps `received` first, so a
  // snapshot taken between its two increments sees one state in flight).
  const long received = halCounter(live, "dds.samples_received");
  const long bad = halCounter(live, "dds.bad_crc");
  ASSERT_GE(bad, 100) << live;
  const long unexplained = received - halCounter(live, "dds.samples_accepted") - bad;
  EXPECT_GE(unexplained, 0) << live;
  EXPECT_LE(unexplained, 1) << live;
  EXPECT_EQ(halCounter(live, "dds.nan") + halCounter(live, "dds.wrong_size") +
                halCounter(live, "dds.bad_header"),
            0)
      << live;
  // Never more bad states counted than the peer injected (it also published before and after).
  const std::string ps = slurp(dir_ / "peer.json");
  EXPECT_GE(jsonNumber(ps, "injected"), static_cast<double>(halCounter(rep, "dds.bad_crc"))) << ps;
  // Nothing executed on a dropped state (a hal_write fault of a loaded machine may still end
  // the run: its ring_full_drops are in the same table); the final counters in the report are
  // the HAL's own.
  EXPECT_EQ(jsonNumber(rep, "nonfinite_blocked"), 0.0) << rep;
  for (const char* k : {"bad_crc", "samples_received", "samples_accepted", "ring_full_drops",
                        "stale_events", "write_errors"}) {
    EXPECT_EQ(halCounter(rep, std::string("dds.") + k), counter(log, k)) << k << "\n"
                                                                         << rep << "\n"
                                                                         << log;
  }
  EXPECT_GE(halCounter(rep, "dds.bad_crc"), bad);
}

INSTANTIATE_TEST_SUITE_P(
    Profiles, DriftdDds,
    ::testing::Values(Case{"unitree_hg", 100, "    unitree:\n      motor_index: [0, 6, 12]\n"},
                      Case{"unitree_go", 104, ""},
                      Case{"ros2_control", 108,
                           "    ros2:\n      command_joints: [ankle, knee, hip]\n"},
                      Case{"drift_native", 112, ""},
                      // dds_write on the executor thread (no send thread), docs/dds.md.
                      Case{"unitree_hg", 116,
                           "    write_from_rt: true\n    unitree:\n      motor_index: [0, 6, 12]\n",
                           "unitree_hg_write_from_rt"}),
    [](const auto& tp) {
      return std::string(tp.param.label != nullptr ? tp.param.label : tp.param.profile);
    });

}  // namespace
