// The DDS robot boundary (docs/safety.md), driftd and drift-ddspeer as separate processes on the
// loopback-only Cyclone config, faults injected into the state samples the peer publishes:
//   - implausible feedback (position beyond the limits, velocity above range, a jump, NaN in a
//     used interface) at activation refuses it before any command is sent, and at run time
//     latches hal_fault naming the joint, the per-sample lines rate-limited;
//   - ros2_control as joint_state_broadcaster publishes it: a gripper joint driftd does not have
//     and NaN effort (the shipped config/dds-ros2-gripper.yaml), a missing joint, samples that
//     arrive but are all dropped;
//   - a robot killed mid-run and restarted at pose 0 gets no step: its first commands lie within
//     feedback.command_bound of its measured position and it is held there.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/integration/dds/process_support.hpp"

namespace {

using drift::test::counter;
using drift::test::jsonNumber;
using drift::test::jsonString;
using drift::test::slurp;
using drift::test::spawn;
using drift::test::waitChild;
namespace fs = std::filesystem;

const std::string kBin = DRIFT_BINARY_DIR_STR;
const std::string kSrc = DRIFT_SOURCE_DIR_STR;
const std::string kXml = DRIFT_DDS_LOOPBACK_XML;
const std::string kPeer = kBin + "/hal/dds/drift-ddspeer";
const std::string kDriftd = kBin + "/daemon/driftd";

size_t occurrences(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1))
    ++n;
  return n;
}

class DriftdDdsSafety : public ::testing::Test {
 protected:
  void SetUp() override {
    setenv("CYCLONEDDS_URI", ("file://" + kXml).c_str(), 1);
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("drift-dds-safety-" + std::string(info->name()) + "-" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  // Three joints within ±2 rad, 4 rad/s; `traj` rows t,hip,knee,ankle.
  fs::path writeConfig(const char* profile, uint32_t domain, const std::string& traj,
                       const std::string& extra = "") {
    std::ofstream(dir_ / "traj.csv") << "t,hip,knee,ankle\n" << traj;
    std::ostringstream y;
    y << "robot:\n  name: dds-safety\n  joints:\n";
    for (const char* n : {"hip", "knee", "ankle"}) {
      y << "    - {name: " << n << ", position_limits: [-2.0, 2.0], velocity_limit: 4.0, "
        << "acceleration_limit: 40.0, effort_limit: 50.0, kp: 80.0, kd: 2.5}\n";
    }
    y << "rates: {action_hz: 50, ticks_per_step: 10}\n"
      << "rt: {priority: 10, lock_memory: false}\n"
      << "queue: {shm_name: /drift-dds-safety-" << domain << "-" << getpid() << ", horizon: 25}\n"
      << "executor: {fault_state: hold, underrun: decelerate}\n"
      << "hal:\n  type: dds\n"
      << "  sim: {inertia: 0.02, damping: 0.05, initial_position: [0.1, 0.2, 0.3]}\n"
      << "  dds:\n    profile: " << profile << "\n    domain_id: " << domain
      << "\n    cyclonedds_config: " << kXml << "\n    state_timeout_ms: 300\n"
      << "    activate_timeout_s: " << activate_timeout_s_ << "\n"
      << extra
      << "policy:\n  source: trajectory\n  trajectory: {file: traj.csv, loop: true, "
         "approach_time_s: 0.5}\n";
    const fs::path p = dir_ / "cfg.yaml";
    std::ofstream(p) << y.str();
    return p;
  }
  // Runs the peer (extra args) and driftd for `seconds`; returns driftd's exit code.
  int run(const fs::path& cfg, const std::vector<std::string>& peer_args, double seconds) {
    std::vector<std::string> pa = {kPeer,
                                   "--config",
                                   cfg.string(),
                                   "--duration",
                                   "90",
                                   "--stats-json",
                                   (dir_ / "peer.json").string()};
    pa.insert(pa.end(), peer_args.begin(), peer_args.end());
    const pid_t peer = spawn(pa, dir_ / "peer.log");
    const pid_t d = spawn({kDriftd, "--config", cfg.string(), "--duration", std::to_string(seconds),
                           "--report-json", (dir_ / "report.json").string(), "--no-status"},
                          dir_ / "driftd.log");
    const int rc = waitChild(d, 120);
    kill(peer, SIGTERM);
    waitChild(peer, 30);
    log_ = slurp(dir_ / "driftd.log");
    rep_ = slurp(dir_ / "report.json");
    peer_ = slurp(dir_ / "peer.json");
    return rc;
  }
  const std::string kTraj =
      "0.0, 0.10, 0.20, 0.30\n1.0, 0.60, -0.30, 0.80\n2.0, 0.10, 0.20, 0.30\n";
  fs::path dir_;
  double activate_timeout_s_ = 20.0;
  std::string log_, rep_, peer_;
};

// The first reply: +12 rad on a joint limited to ±2 rad. Activation is refused naming
// the joint, and the robot never receives a command.
TEST_F(DriftdDdsSafety, ActivationRefusesAnImpossiblePositionBeforeAnyCommand) {
  for (const char* profile : {"ros2_control", "unitree_hg"}) {
    SCOPED_TRACE(profile);
    const auto cfg = writeConfig(profile, profile[0] == 'r' ? 160 : 161, kTraj);
    const int rc = run(cfg, {"--fault", "bad-position", "--fault-joint", "1"}, 3);
    EXPECT_EQ(rc, 1) << log_;
    EXPECT_NE(log_.find("refusing activation: joint 'knee' reported position +12.000 rad, "
                        "outside [-2.000, +2.000] by more than 0.200 rad"),
              std::string::npos)
        << log_;
    EXPECT_EQ(jsonNumber(peer_, "commands"), 0.0) << "no command may reach the robot: " << peer_;
  }
}

struct RunTimeCase {
  const char* fault;
  uint32_t domain;
  const char* line;  // what the fault's log line must say
};

class DriftdDdsRunTime : public DriftdDdsSafety,
                         public ::testing::WithParamInterface<RunTimeCase> {};

TEST_P(DriftdDdsRunTime, ImplausibleFeedbackLatchesHalFaultNamingTheJoint) {
  const auto cfg = writeConfig("ros2_control", GetParam().domain, kTraj);
  const int rc =
      run(cfg, {"--fault", GetParam().fault, "--fault-joint", "2", "--fault-after", "1.0"}, 4);
  EXPECT_EQ(rc, 3) << "a latched fault exits 3: " << log_;
  EXPECT_EQ(jsonString(rep_, "fault"), "hal_fault") << rep_;
  EXPECT_NE(
      log_.find(std::string("dds: FAULT implausible feedback: joint 'ankle' ") + GetParam().line),
      std::string::npos)
      << log_;
  EXPECT_EQ(counter(log_, "plausibility_faults"), 1) << log_;
  // Every later sample is refused too, but logged at the 1st, 2nd, 4th, 8th ... time only.
  const long refused = counter(log_, "implausible") + counter(log_, "nan");
  EXPECT_GT(refused, 10) << log_;
  const size_t lines = occurrences(log_, "joint 'ankle'");
  EXPECT_GE(lines, 3U) << log_;
  EXPECT_LE(lines, 2U + static_cast<size_t>(std::log2(static_cast<double>(refused)))) << log_;
  EXPECT_NE(log_.find("not logged since the last line (logged at 1, 2, 4, 8, ...)"),
            std::string::npos)
      << log_;
  EXPECT_EQ(jsonNumber(rep_, "nonfinite_blocked"), 0.0) << rep_;
}

INSTANTIATE_TEST_SUITE_P(
    Faults, DriftdDdsRunTime,
    ::testing::Values(RunTimeCase{"bad-position", 170, "reported position +12.000 rad"},
                      RunTimeCase{"bad-velocity", 171,
                                  "reported velocity +40.000 rad/s, beyond 12.000"},
                      RunTimeCase{"jump", 172, "position jumped by +1."},
                      RunTimeCase{"nan", 173, "reported a non-finite position (nan)"},
                      RunTimeCase{"nan-velocity", 174, "reported a non-finite velocity (nan)"}),
    [](const auto& tp) {
      std::string s = tp.param.fault;
      for (auto& ch : s)
        if (ch == '-') ch = '_';
      return s;
    });

// The shipped example: a gripper joint driftd does not drive, NaN effort on every joint.
TEST_F(DriftdDdsSafety, Ros2GripperAndNanEffortExampleTracks) {
  std::string y = slurp(kSrc + "/config/dds-ros2-gripper.yaml");
  auto replace = [&y](const std::string& from, const std::string& to) {
    const size_t p = y.find(from);
    ASSERT_NE(p, std::string::npos) << from;
    y.replace(p, from.size(), to);
  };
  replace("domain_id: 0 ", "domain_id: 163 ");
  replace("cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml", "cyclonedds_config: " + kXml);
  replace("shm_name: /driftd-ros2-gripper",
          "shm_name: /drift-dds-gripper-" + std::to_string(getpid()));
  replace("file: trajectories/sim_reach.csv",
          "file: " + kSrc + "/config/trajectories/sim_reach.csv");
  replace("priority: 80", "priority: 10");
  replace("priority: 79", "priority: 9");
  // This test is about mapping and NaN, not timing: a deep command ring keeps a test machine's
  // load from turning into a hal_write fault (that is run_dds_load_test.sh's business).
  replace("state_timeout_ms: 100", "state_timeout_ms: 300\n    command_ring: 256");
  const fs::path cfg = dir_ / "gripper.yaml";
  std::ofstream(cfg) << y;
  const int rc = run(cfg, {"--extra-joint", "gripper_finger_joint", "--fault", "nan-effort"}, 4);
  ASSERT_EQ(rc, 0) << log_;
  EXPECT_EQ(jsonString(rep_, "fault"), "none") << rep_;
  EXPECT_EQ(occurrences(log_, "ignored: gripper_finger_joint"), 1U) << log_;
  EXPECT_EQ(counter(log_, "extra_joints"), 1) << log_;
  EXPECT_EQ(counter(log_, "nan"), 0) << log_;
  EXPECT_GT(counter(log_, "nan_ignored"), 300) << log_;
  EXPECT_GT(counter(log_, "samples_accepted"), 300) << log_;
  EXPECT_GT(jsonNumber(peer_, "commands"), 300.0) << peer_;
  EXPECT_GT(jsonNumber(peer_, "max_excursion"), 0.1) << "the arm moved: " << peer_;
}

TEST_F(DriftdDdsSafety, Ros2MissingJointIsAnErrorNamingIt) {
  const auto cfg = writeConfig("ros2_control", 164, kTraj);
  EXPECT_EQ(run(cfg, {"--drop-joint", "knee"}, 3), 1) << log_;
  EXPECT_NE(log_.find("missing from the message: knee"), std::string::npos) << log_;
  EXPECT_EQ(jsonNumber(peer_, "commands"), 0.0) << peer_;
}

// Samples arrive but every one is dropped: the hint says so, not "is the robot running".
TEST_F(DriftdDdsSafety, ActivationHintWhenEverySampleIsDropped) {
  activate_timeout_s_ = 2.0;
  const auto cfg = writeConfig("ros2_control", 165, kTraj);
  EXPECT_EQ(run(cfg, {"--fault", "wrong-size"}, 3), 1) << log_;
  EXPECT_NE(log_.find("samples received, all dropped (bad_crc 0, bad_header 0, wrong_size "),
            std::string::npos)
      << log_;
  EXPECT_EQ(log_.find("is the robot"), std::string::npos) << log_;
  // One line per dropped sample would be ~1000 here: logged at the 1st, 2nd, 4th, 8th ... only.
  const size_t lines =
      occurrences(log_, "dds: dropped a state sample on 'rt/joint_states': wrong_size;");
  EXPECT_GE(lines, 5U) << log_;
  EXPECT_LE(lines, 12U) << log_;
}

// The restart: the robot dies mid-run and comes back at pose 0, far from the pose that
// was held. Its first commands start where it stands, and it stays there until a reset.
TEST_F(DriftdDdsSafety, RestartedRobotGetsNoStep) {
  // Every trajectory point is at least 0.6 rad from 0 on some joint.
  const auto cfg =
      writeConfig("ros2_control", 166,
                  "0.0, 0.80, -0.90, 1.00\n1.0, 1.20, -0.60, 0.70\n2.0, 0.80, -0.90, 1.00\n");
  const pid_t peer1 =
      spawn({kPeer, "--config", cfg.string(), "--duration", "90"}, dir_ / "peer1.log");
  const pid_t d = spawn({kDriftd, "--config", cfg.string(), "--duration", "9", "--report-json",
                         (dir_ / "report.json").string(), "--no-status"},
                        dir_ / "driftd.log");
  // Until driftd is active (its lifecycle line), then 2 s of tracking.
  for (int i = 0;
       i < 600 && slurp(dir_ / "driftd.log").find("lifecycle: inactive -> ") == std::string::npos;
       ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  kill(peer1, SIGKILL);
  waitChild(peer1, 30);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const pid_t peer2 =
      spawn({kPeer, "--config", cfg.string(), "--duration", "90", "--zero-pose",
             "--record-commands", "50", "--stats-json", (dir_ / "peer2.json").string()},
            dir_ / "peer2.log");
  const int rc = waitChild(d, 120);
  kill(peer2, SIGTERM);
  waitChild(peer2, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string rep = slurp(dir_ / "report.json");
  const std::string ps = slurp(dir_ / "peer2.json");
  EXPECT_EQ(rc, 3) << log;
  EXPECT_EQ(jsonString(rep, "fault"), "hal_stale") << rep;
  EXPECT_EQ(counter(log, "recoveries"), 1) << log;
  EXPECT_NE(log.find("the hold pose is re-seeded from the measured state"), std::string::npos)
      << log;
  EXPECT_GT(counter(log, "commands_withheld"), 0) << "nothing is sent while stale: " << log;
  ASSERT_EQ(jsonNumber(ps, "recorded_commands"), 50.0) << ps;
  // feedback.command_bound (0.1 rad); the held pose was >= 0.6 rad away.
  EXPECT_LE(jsonNumber(ps, "first_commands_max_offset"), 0.1) << ps;
  // Held at the measured position: no motion until `driftctl reset`.
  EXPECT_LT(jsonNumber(ps, "max_excursion"), 0.05) << ps;
}

// A plausibility fault cleared by `driftctl reset` only once the robot reports plausible states
// again: refused (driftctl exit 5, the reason names the joint and the check) while the peer
// still sends +12 rad on the ankle, accepted after the peer went back to its true state for more
// than feedback.recovery_ms, and every command after the fault ended lies within
// feedback.command_bound of the robot's position (no step on resuming).
TEST_F(DriftdDdsSafety, ResetAfterAPlausibilityFaultOnceTheFeedbackIsPlausibleAgain) {
  const auto cfg = writeConfig("ros2_control", 175, kTraj);
  const std::string shm = "/drift-dds-safety-reset-" + std::to_string(getpid());
  const pid_t peer = spawn({kPeer, "--config", cfg.string(), "--duration", "90", "--stats-json",
                            (dir_ / "peer.json").string(), "--fault", "bad-position",
                            "--fault-joint", "2", "--fault-after", "1.0", "--fault-for", "4.0"},
                           dir_ / "peer.log");
  const pid_t d = spawn({kDriftd, "--config", cfg.string(), "--duration", "14", "--report-json",
                         (dir_ / "report.json").string(), "--no-status", "--shm-name", shm},
                        dir_ / "driftd.log");
  auto waitFor = [this](const std::string& text) {
    for (int i = 0; i < 1200; ++i) {
      if (slurp(dir_ / "driftd.log").find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  };
  auto ctl = [&](const std::string& tag) {
    const pid_t c =
        spawn({kBin + "/daemon/driftctl", "--shm-name", shm, "--timeout", "10", "reset"},
              dir_ / (tag + ".log"));
    return waitChild(c, 60);
  };
  const bool faulted = waitFor("dds: FAULT implausible feedback: joint 'ankle'");
  const auto fault_seen = std::chrono::steady_clock::now();
  int refused = -1, done = -1;
  if (faulted) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    refused = ctl("reset-1");
    // The peer's fault ends 4 s after it began; then > recovery_ms (200 ms) of plausible states.
    std::this_thread::sleep_until(fault_seen + std::chrono::milliseconds(5000));
    done = ctl("reset-2");
  }
  const int rc = waitChild(d, 120);
  kill(peer, SIGTERM);
  waitChild(peer, 30);
  const std::string log = slurp(dir_ / "driftd.log");
  const std::string ps = slurp(dir_ / "peer.json");
  ASSERT_TRUE(faulted) << log;
  EXPECT_EQ(refused, 5) << slurp(dir_ / "reset-1.log") << log;
  EXPECT_EQ(occurrences(log,
                        "reset refused: hal.dds: the robot did not recover: its feedback is "
                        "still implausible: joint 'ankle' reported position +12.000 rad"),
            1U)
      << log;
  EXPECT_EQ(done, 0) << slurp(dir_ / "reset-2.log") << log;
  EXPECT_NE(slurp(dir_ / "reset-2.log").find("reset done: executor active again"),
            std::string::npos)
      << slurp(dir_ / "reset-2.log");
  EXPECT_EQ(rc, 3) << "a fault was latched during the run: " << log;
  EXPECT_EQ(counter(log, "plausibility_faults"), 1) << log;
  // The run went on after the reset (the peer received commands for seconds after its fault).
  EXPECT_GT(jsonNumber(ps, "after_fault_commands"), 500.0) << ps;
  EXPECT_LE(jsonNumber(ps, "after_fault_max_offset"), 0.1) << ps;  // feedback.command_bound
}

}  // namespace
