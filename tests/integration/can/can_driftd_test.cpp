// driftd with hal: can as a real process against drift-canmotors (simulated MIT motors on two
// mock buses reachable over UNIX-domain SOCK_SEQPACKET sockets), 7 motors at 500 Hz running the
// trajectory source. One healthy run tracks the trajectory; every fault run injects one fault
// and checks that it ends in the configured safe state (damp) with the right counter and a log
// line naming the motor and the cause, and that the frame log never shows a non-finite or
// out-of-limit command.
//
// Timing: these run in wall-clock time on a shared machine, so the HAL reply timeout is 150 ms
// and the assertions are on counts and states, never on how fast something happened.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "comms/can/cia402.hpp"
#include "comms/can/frame.hpp"
#include "comms/can/mit_codec.hpp"
#include "hal/can/can_counters.hpp"
#include "hal/can/can_hal_config.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift {
namespace {

namespace cc = comms::can;
namespace mit = comms::can::mit;

std::string tmp(const std::string& name) {
  return "/tmp/drift-canit-" + std::to_string(getpid()) + "-" + name;
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) {
    s.replace(p, from.size(), to);
  }
}

struct ScenarioRun {
  int driftd_rc = -1;
  std::string out;                      // driftd stdout + stderr
  std::string report;                   // driftd --report-json
  std::string motors;                   // drift-canmotors --report
  std::string live;                     // driftctl stats --json while driftd ran (if asked)
  std::vector<cc::LoggedFrame> frames;  // the HAL's frame log
  config::Config cfg;
  hal::CanHalConfig can;
};

// `during(shm_name, driftd_log)` runs while driftd does (driftctl commands mid-run); `edit`
// changes the YAML before it is written; `live_until`: poll `driftctl stats --json` (another
// process) while driftd runs until it holds.
ScenarioRun runScenario(
    const std::string& tag, const std::vector<std::string>& faults, bool damiao_j7 = false,
    const std::string& config = "can-mit.yaml", double duration_s = 4.0,
    const std::function<void(const std::string&, const std::string&)>& during = {},
    const std::function<void(std::string&)>& edit = {},
    const std::function<bool(const std::string&)>& live_until = {}) {
  ScenarioRun run;
  std::string y = test::readFile(test::sourceDir() + "/config/" + config);
  replaceAll(y, "/tmp/drift-can-mit-bus0.sock", tmp(tag + "-bus0.sock"));
  replaceAll(y, "/tmp/drift-can-mit-bus1.sock", tmp(tag + "-bus1.sock"));
  replaceAll(y, "/tmp/drift-can-cia402-bus0.sock", tmp(tag + "-bus0.sock"));
  replaceAll(y, "reply_timeout_ms: 20",
             "frame_log: " + tmp(tag + "-frames.log") + "\n    reply_timeout_ms: 150");
  replaceAll(y, "file: trajectories/", "file: " + test::sourceDir() + "/config/trajectories/");
  if (damiao_j7) {
    replaceAll(y, "    buses:\n",
               "    models:\n      ak70-10-dm: {p_max: 12.5, v_max: 50.0, t_max: 25.0, "
               "kp_max: 500.0, kd_max: 5.0, reply: damiao8}\n    buses:\n");
    replaceAll(y, "{joint: j7, bus: bus1, id: 7, protocol: mit, model: ak70-10}",
               "{joint: j7, bus: bus1, id: 7, protocol: mit, model: ak70-10-dm}");
  }
  if (edit) edit(y);
  const std::string cfg_path = tmp(tag + ".yaml");
  std::ofstream(cfg_path) << y;
  auto cfg = config::loadConfig(cfg_path);
  EXPECT_TRUE(cfg) << cfg.error();
  if (!cfg) return run;
  run.cfg = cfg.value();
  run.can = *run.cfg.hal.can;

  const std::string ready = tmp(tag + ".ready");
  ::unlink(ready.c_str());
  std::vector<std::string> margv = {test::binaryDir() + "/hal/drift-canmotors",
                                    "--config",
                                    cfg_path,
                                    "--report",
                                    tmp(tag + "-motors.json"),
                                    "--ready-file",
                                    ready};
  for (const auto& f : faults) {
    margv.push_back("--fault");
    margv.push_back(f);
  }
  test::Child motors(margv, tmp(tag + "-motors.log"));
  EXPECT_GT(motors.pid(), 0);
  for (int i = 0; i < 1500 && ::access(ready.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(::access(ready.c_str(), F_OK), 0) << motors.output();

  const std::string shm = test::uniqueShmName(tag);
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg_path, "--duration",
                 std::to_string(duration_s), "--report-json", tmp(tag + ".json"), "--shm-name", shm,
                 "--no-status"},
                tmp(tag + "-driftd.log"));
  if (during) during(shm, tmp(tag + "-driftd.log"));
  if (live_until) {
    run.live =
        test::pollDriftctlStats(test::binaryDir(), shm, live_until, [&d] { return d.running(); });
  }
  run.driftd_rc = d.wait(120);
  run.out = d.output();
  motors.signal(SIGTERM);
  EXPECT_EQ(motors.wait(60), 0) << motors.output();
  run.report = test::readFile(tmp(tag + ".json"));
  run.motors = test::readFile(tmp(tag + "-motors.json"));
  std::ifstream in(tmp(tag + "-frames.log"));
  std::string line;
  while (std::getline(in, line)) {
    auto lf = cc::parseCandump(line);
    EXPECT_TRUE(lf) << line;
    if (lf) run.frames.push_back(*lf);
  }
  return run;
}

size_t countLines(const std::string& out, const std::vector<std::string>& parts) {
  size_t n = 0, start = 0;
  while (start < out.size()) {
    size_t end = out.find('\n', start);
    if (end == std::string::npos) end = out.size();
    const std::string l = out.substr(start, end - start);
    bool all = true;
    for (const auto& p : parts)
      all = all && l.find(p) != std::string::npos;
    n += all ? 1 : 0;
    start = end + 1;
  }
  return n;
}

struct FrameCheck {
  size_t commands = 0;
  size_t damp = 0;
  size_t unsafe_after_fault = 0;
  size_t out_of_limits = 0;
  std::vector<size_t> per_motor = std::vector<size_t>(7, 0);
};

// Every MIT command in the HAL's frame log: finite (the codec cannot even carry NaN, so this is
// about decoded values inside the joint limits), and after the first damp command only damp ones.
FrameCheck checkFrames(const ScenarioRun& run) {
  FrameCheck fc;
  bool faulted = false;
  for (const auto& lf : run.frames) {
    const cc::Frame& f = lf.frame;
    if (f.isError()) continue;
    if (f.rawId() > 0x200 && f.rawId() < 0x280) {  // CiA 402 RPDO1: the target position
      const auto p = cc::cia402::parseRpdo1(f);
      for (const auto& m : run.can.motors) {
        if (!p || m.protocol != hal::CanProtocol::kCia402 || f.rawId() != 0x200 + m.id) continue;
        const auto& j = run.cfg.robot.joints[m.joint_index];
        const double q =
            m.direction * (p->target_position / m.counts_per_rad - m.zero_offset) / m.gear_ratio;
        ++fc.commands;
        ++fc.per_motor[m.joint_index];
        if (q < j.position_min - 1e-3 || q > j.position_max + 1e-3) ++fc.out_of_limits;
      }
      continue;
    }
    if (f.rawId() < 1 || f.rawId() > 7 || mit::asSpecial(f)) continue;
    const auto& m = run.can.motors[f.rawId() - 1];
    const auto d = mit::unpackCommand(f, m.range);
    if (!d) continue;
    const auto& j = run.cfg.robot.joints[m.joint_index];
    ++fc.commands;
    ++fc.per_motor[f.rawId() - 1];
    const double q = m.direction * (d->p - m.zero_offset) / m.gear_ratio;
    const double eps = 25.0 / 65535.0;
    if (!std::isfinite(q) || q < j.position_min - eps || q > j.position_max + eps ||
        std::abs(d->v) > j.velocity_max * m.gear_ratio + 100.0 / 4095 ||
        std::abs(d->t) > j.effort_max / m.gear_ratio + 36.0 / 4095) {
      ++fc.out_of_limits;
    }
    const bool damp = d->kp == 0.0 && std::abs(d->kd - run.can.damp_kd) <= 5.0 / 4095;
    // Bring-up keep-alives (kp = kd = 0) come before any tracking command; they are not damp.
    if (damp) {
      faulted = true;
      ++fc.damp;
    } else if (faulted) {
      ++fc.unsafe_after_fault;
    }
  }
  return fc;
}

TEST(CanDriftd, SevenMitMotorsOnTwoBusesTrackTheTrajectory) {
  const ScenarioRun run = runScenario("healthy", {});
  ASSERT_EQ(run.driftd_rc, 0) << run.out;
  EXPECT_EQ(countLines(run.out, {"can: 7 motors up on 2 buses"}), 1U) << run.out;
  EXPECT_EQ(test::jsonNumber(run.report, "faults"), 0) << run.out;
  EXPECT_NE(run.report.find("\"hal\":\"can\""), std::string::npos);
  EXPECT_NE(run.report.find("\"safe_stop\":true"), std::string::npos);
  const double ticks = test::jsonNumber(run.report, "ticks");
  EXPECT_GT(ticks, 1000);  // 4 s at 500 Hz, minus a loaded machine
  const double err = test::jsonNumber(run.report, "max_tracking_error_rad");
  EXPECT_LT(err, 0.1);
  std::printf("[ CAN      ] healthy run: %.0f ticks, max tracking error %.4f rad\n", ticks, err);
  const FrameCheck fc = checkFrames(run);
  EXPECT_EQ(fc.out_of_limits, 0U);
  for (size_t i = 0; i < 7; ++i)
    EXPECT_GT(fc.per_motor[i], 1000U) << "motor " << i + 1;
  // The safe stop at the end sends damp commands; nothing but damp follows them.
  EXPECT_EQ(fc.unsafe_after_fault, 0U);
  for (const char* j : {"j1", "j2", "j3", "j4", "j5", "j6", "j7"}) {
    EXPECT_EQ(countLines(run.out, {std::string("can: counters motor '") + j + "'", "timeouts 0",
                                   "malformed 0", "nonfinite 0", "faults 0 cause none"}),
              1U)
        << j << "\n"
        << run.out;
  }
  EXPECT_EQ(countLines(run.out, {"can: counters bus bus0", "rx_unknown 0", "bus_off 0"}), 1U);
  EXPECT_EQ(countLines(run.out, {"FAULT"}), 0U) << run.out;
}

TEST(CanDriftd, Cia402GantryTracksTheTrajectory) {
  const ScenarioRun run = runScenario("cia402", {}, false, "can-cia402.yaml");
  ASSERT_EQ(run.driftd_rc, 0) << run.out;
  EXPECT_EQ(countLines(run.out, {"can: 3 motors up on 1 bus"}), 1U) << run.out;
  EXPECT_EQ(test::jsonNumber(run.report, "faults"), 0) << run.out;
  const double ticks = test::jsonNumber(run.report, "ticks");
  const double err = test::jsonNumber(run.report, "max_tracking_error_rad");
  EXPECT_GT(ticks, 1000);
  EXPECT_LT(err, 0.1);
  std::printf("[ CAN      ] CiA 402 run: %.0f ticks, max tracking error %.4f rad\n", ticks, err);
  const FrameCheck fc = checkFrames(run);
  EXPECT_EQ(fc.out_of_limits, 0U);
  for (size_t i = 0; i < 3; ++i)
    EXPECT_GT(fc.per_motor[i], 1000U) << "drive " << i + 1;
  for (const char* j : {"x", "y", "z"}) {
    EXPECT_EQ(countLines(run.out, {std::string("can: counters motor '") + j + "'", "timeouts 0",
                                   "emcy 0", "faults 0 cause none"}),
              1U)
        << j << "\n"
        << run.out;
  }
  EXPECT_EQ(countLines(run.out, {"FAULT"}), 0U) << run.out;
}

struct Scenario {
  const char* name;
  std::vector<std::string> faults;
  bool damiao_j7;
  std::vector<std::string> fault_motors;  // joints whose FAULT line must appear
  std::string cause;                      // in the FAULT line and the counter summary
  std::vector<std::string> counter;       // in the counter summary line of the bus/motor
  std::string counter_not = "\x01";       // must not be in that line (a zero count)
};

// Names the parameter in test listings instead of dumping its bytes.
void PrintTo(const Scenario& sc, std::ostream* os) {
  *os << sc.name;
}

class CanDriftdFaults : public ::testing::TestWithParam<Scenario> {};

TEST_P(CanDriftdFaults, EndsInTheDampSafeStateWithCounterAndLogLine) {
  const Scenario& sc = GetParam();
  const ScenarioRun run = runScenario(sc.name, sc.faults, sc.damiao_j7);
  ASSERT_NE(run.report.find("\"driftd\""), std::string::npos) << run.out;
  EXPECT_GE(test::jsonNumber(run.report, "faults"), 1) << run.out;
  // The safe stop was reached, but a fault was latched: exit 3 (docs/operations.md).
  EXPECT_EQ(run.driftd_rc, 3) << run.out;
  EXPECT_NE(run.report.find("\"fault\":\"hal_fault\""), std::string::npos) << run.report;
  for (const auto& j : sc.fault_motors) {
    EXPECT_EQ(countLines(run.out, {"can: FAULT motor '" + j + "'", sc.cause, "safe state: damp"}),
              1U)
        << j << "\n"
        << run.out;
    EXPECT_EQ(
        countLines(run.out, {"can: counters motor '" + j + "'", "faults 1 cause " + sc.cause}), 1U)
        << j << "\n"
        << run.out;
  }
  EXPECT_EQ(countLines(run.out, sc.counter), 1U) << run.out;
  std::vector<std::string> zero = sc.counter;
  zero.push_back(sc.counter_not);
  EXPECT_EQ(countLines(run.out, zero), 0U) << run.out;
  // Shown in the test output: the fault lines and the counters of the faulted motors.
  std::istringstream lines(run.out);
  for (std::string l; std::getline(lines, l);) {
    if (l.find("can: FAULT") != std::string::npos ||
        (l.find("can: counters") != std::string::npos && l.find("faults 1") != std::string::npos)) {
      std::printf("[ CAN      ] %s\n", l.substr(l.find("can: ")).c_str());
    }
  }
  const FrameCheck fc = checkFrames(run);
  EXPECT_GT(fc.commands, 7U * 300U);
  EXPECT_GT(fc.damp, 0U);
  EXPECT_EQ(fc.unsafe_after_fault, 0U) << "a non-damp command after the fault";
  EXPECT_EQ(fc.out_of_limits, 0U);
}

// A motor that stops replying: its counters are live in shm telemetry while driftd runs (read by
// driftctl from another process), exactly one timeout and one latched fault, and the report's
// final values equal the HAL's own counter summary line.
TEST(CanDriftd, MotorCountersLiveInTelemetry) {
  const ScenarioRun run =
      runScenario("live_counters", {"lost_replies:j3:1.5:1.0"}, false, "can-mit.yaml", 4.0, {}, {},
                  [](const std::string& j) { return test::halCounter(j, "can.j3.timeouts") >= 1; });
  ASSERT_FALSE(run.live.empty()) << run.out;
  EXPECT_EQ(test::halCounter(run.live, "can.j3.timeouts"), 1) << run.live;
  EXPECT_EQ(test::halCounter(run.live, "can.j3.faults"), 1) << run.live;
  EXPECT_EQ(test::halCounter(run.live, "can.faults"), 1) << run.live;
  EXPECT_EQ(test::halCounter(run.live, "can.fault_latched"), 1) << run.live;
  EXPECT_EQ(test::halCounter(run.live, "can.j3.fault_cause"),
            static_cast<long>(hal::CanFaultCause::kReplyTimeout))
      << run.live;
  for (const char* j : {"j1", "j2", "j4", "j5", "j6", "j7"}) {
    EXPECT_EQ(test::halCounter(run.live, std::string("can.") + j + ".timeouts"), 0) << j;
    EXPECT_GT(test::halCounter(run.live, std::string("can.") + j + ".replies"), 0) << j;
  }
  EXPECT_EQ(test::halCounter(run.live, "can.bus0.bus_off"), 0) << run.live;
  EXPECT_NE(run.live.find("\"hal\":\"can\""), std::string::npos) << run.live;
  // Final values: report (from shm) == the HAL's summary at deactivation.
  for (const char* k : {"timeouts", "missed_replies", "replies", "commands", "faults"}) {
    const long v = test::halCounter(run.report, std::string("can.j3.") + k);
    EXPECT_EQ(countLines(run.out, {"can: counters motor 'j3'",
                                   std::string(" ") + k + " " + std::to_string(v) + " "}),
              1U)
        << k << " = " << v << "\n"
        << run.out;
  }
  for (const char* k : {"tx", "rx", "rx_unknown", "tx_errors", "error_frames"}) {
    const long v = test::halCounter(run.report, std::string("can.bus1.") + k);
    EXPECT_EQ(countLines(run.out, {"can: counters bus bus1",
                                   std::string(" ") + k + " " + std::to_string(v) + " "}),
              1U)
        << k << " = " << v << "\n"
        << run.out;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Injected, CanDriftdFaults,
    ::testing::Values(Scenario{"lost_replies",
                               {"lost_replies:j3:1.5:1.0"},
                               false,
                               {"j3"},
                               "reply timeout",
                               {"can: counters motor 'j3'", "timeouts 1"}},
                      Scenario{"late_replies",
                               {"late_replies:j5:1.5:0:300"},
                               false,
                               {"j5"},
                               "reply timeout",
                               {"can: counters motor 'j5'", "timeouts 1"}},
                      Scenario{"wrong_id",
                               {"wrong_id:j2:1.5"},
                               false,
                               {"j2"},
                               "reply timeout",
                               {"can: counters bus bus0", "rx_unknown "},
                               "rx_unknown 0 "},
                      Scenario{"malformed",
                               {"malformed:j6:1.5"},
                               false,
                               {"j6"},
                               "malformed reply",
                               {"can: counters motor 'j6'", "malformed "},
                               "malformed 0 "},
                      Scenario{"motor_error",
                               {"motor_error:j7:1.5:0:10"},
                               true,
                               {"j7"},
                               "motor error",
                               {"can: FAULT motor 'j7'", "code 0xa (overcurrent)"}},
                      Scenario{"silent",
                               {"silent:j1:1.5"},
                               false,
                               {"j1"},
                               "reply timeout",
                               {"can: counters motor 'j1'", "timeouts 1"}},
                      Scenario{"error_passive",
                               {"error_passive:bus0:1.5"},
                               false,
                               {"j1", "j2", "j3", "j4"},
                               "bus error-passive",
                               {"can: counters bus bus0", "error_passive 1"}},
                      Scenario{"bad_position",
                               {"bad_position:j3:1.5:0:12.5"},
                               false,
                               {"j3"},
                               "implausible position",
                               {"can: counters motor 'j3'", "implausible "},
                               "implausible 0 "},
                      Scenario{"bus_off",
                               {"bus_off:bus1:1.5:0.3"},
                               false,
                               {"j5", "j6", "j7"},
                               "bus-off",
                               {"can: counters bus bus1", "bus_off 1 restarts 1"}}),
    [](const auto& tp) { return std::string(tp.param.name); });

}  // namespace
}  // namespace drift

namespace drift {
namespace {

// Waits (bounded) until the file contains `text`.
bool waitForText(const std::string& path, const std::string& text, double timeout_s) {
  for (int i = 0; i < static_cast<int>(timeout_s * 50); ++i) {
    if (test::readFile(path).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

struct CtlResult {
  int rc = -1;
  std::string out;
};

CtlResult driftctl(const std::string& shm, const std::string& cmd, const std::string& tag) {
  test::Child c({test::binaryDir() + "/daemon/driftctl", "--shm-name", shm, "--timeout", "10", cmd},
                tmp(tag + "-ctl.log"));
  CtlResult r;
  r.rc = c.wait(60);
  r.out = c.output();
  return r;
}

// MIT commands with kp > 0 farther than `bound` (joint side) from the motor's last reply.
size_t stepsBeyond(const ScenarioRun& run, double bound) {
  std::vector<double> last(7, 0.0);
  std::vector<bool> seen(7, false);
  size_t steps = 0;
  for (const auto& lf : run.frames) {
    const cc::Frame& f = lf.frame;
    if (f.isError()) continue;
    if (f.rawId() == 0) {  // replies of the cheetah-format motors (reply id 0)
      for (size_t i = 0; i < 7; ++i) {
        const auto& m = run.can.motors[i];
        const auto id = mit::replyMotorId(f, m.range.reply);
        if (m.reply_id != 0 || !id || *id != m.id) continue;
        if (const auto rep = mit::parseReply(f, m.range)) {
          last[i] = rep->p;
          seen[i] = true;
        }
      }
      continue;
    }
    if (f.rawId() < 1 || f.rawId() > 7 || mit::asSpecial(f)) continue;
    const size_t i = f.rawId() - 1;
    const auto& m = run.can.motors[i];
    const auto d = mit::unpackCommand(f, m.range);
    // One position code of slack: 25 rad / 65535 at the motor.
    if (d && d->kp > 0.0 && seen[i] &&
        std::abs(d->p - last[i]) > bound * m.gear_ratio + 25.0 / 65535.0)
      ++steps;
  }
  return steps;
}

TEST(CanDriftdReset, ResetRefusedWhileSilentRecoversOnceTheMotorRepliesAgain) {
  CtlResult refused, done;
  const ScenarioRun run = runScenario(
      "reset", {"silent:j1:1.0:3.0"}, false, "can-mit.yaml", 9.0,
      [&](const std::string& shm, const std::string& log) {
        ASSERT_TRUE(waitForText(log, "can: FAULT motor 'j1'", 60)) << test::readFile(log);
        refused = driftctl(shm, "reset", "reset-1");
        // j1 answers again 4 s after the motors' first command; the fault came at ~1.15 s.
        std::this_thread::sleep_for(std::chrono::milliseconds(3500));
        done = driftctl(shm, "reset", "reset-2");
      });
  EXPECT_EQ(refused.rc, 5) << refused.out;
  EXPECT_NE(refused.out.find("reset refused by driftd: the HAL's fault persists"),
            std::string::npos)
      << refused.out;
  EXPECT_EQ(countLines(run.out, {"reset refused: hal.can: motor 'j1' (bus0 id 1, mit ak80-9) did "
                                 "not recover: reply timeout"}),
            1U)
      << run.out;
  EXPECT_EQ(done.rc, 0) << done.out << "\n" << run.out;
  EXPECT_NE(done.out.find("reset done: executor active again"), std::string::npos) << done.out;
  EXPECT_EQ(countLines(run.out, {"motor 'j1'", "recovered from reply timeout"}), 1U) << run.out;
  EXPECT_EQ(countLines(run.out, {"fault cleared by the executor's reset"}), 1U) << run.out;
  // A fault was latched during the run: exit 3 even though it was reset.
  EXPECT_EQ(run.driftd_rc, 3) << run.out;
  // Never a step: no stiff command beyond max_position_step from the measured position, and j1
  // tracked again after the reset (stiff commands in the run's last second).
  EXPECT_EQ(stepsBeyond(run, run.can.max_position_step), 0U);
  size_t late_stiff = 0;
  const int64_t end_ns = run.frames.empty() ? 0 : run.frames.back().stamp_ns;
  for (const auto& lf : run.frames) {
    if (lf.stamp_ns < end_ns - 1'500'000'000LL || lf.frame.rawId() != 1 || mit::asSpecial(lf.frame))
      continue;
    const auto d = mit::unpackCommand(lf.frame, run.can.motors[0].range);
    if (d && d->kp > 0.0) ++late_stiff;
  }
  EXPECT_GT(late_stiff, 100U);
}

TEST(CanDriftdStop, HoldThenDampHoldsTheStoppedPoseBeforeDamping) {
  const ScenarioRun run =
      runScenario("stophold", {}, false, "can-mit.yaml", 3.0, {}, [](std::string& y) {
        replaceAll(y, "  fault_state: damp\n",
                   "  fault_state: damp\n  stop_mode: hold_then_damp\n  stop_hold_s: 1.0\n");
      });
  ASSERT_EQ(run.driftd_rc, 0) << run.out;
  EXPECT_EQ(run.cfg.executor.stop_mode, config::StopMode::kHoldThenDamp);
  EXPECT_EQ(countLines(run.out, {"safe stop: holding the stopped position for 1.0",
                                 "executor.stop_mode: hold_then_damp"}),
            1U)
      << run.out;
  // The stiff hold lasts at least stop_hold_s between the standstill (the last command with a
  // non-zero velocity) and the first damp command of the deactivation.
  int64_t last_moving = -1, first_damp = -1;
  for (const auto& lf : run.frames) {
    const cc::Frame& f = lf.frame;
    if (f.isError() || f.rawId() != 1 || mit::asSpecial(f)) continue;
    const auto d = mit::unpackCommand(f, run.can.motors[0].range);
    if (!d) continue;
    if (d->kp > 0.0 && std::abs(d->v) > 0.05) {  // zero encodes as half a 12-bit code
      last_moving = lf.stamp_ns;
      first_damp = -1;
    }
    if (d->kp == 0.0 && d->kd > 0.0 && first_damp < 0 && last_moving >= 0) first_damp = lf.stamp_ns;
  }
  ASSERT_GT(last_moving, 0);
  ASSERT_GT(first_damp, 0);
  EXPECT_GE(first_damp - last_moving, 1'000'000'000LL);
  std::printf("[ CAN      ] stop hold: %.3f s from standstill to the first damp command\n",
              static_cast<double>(first_damp - last_moving) * 1e-9);
}

}  // namespace
}  // namespace drift
