// driftctl against a running driftd (real processes): status, watch, stats --json, estop,
// reset, dump-chunk and plot.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "rt/shm_segment.hpp"
#include "rt/telemetry.hpp"
#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

rt::TelemetrySnapshot snapshot(const std::string& shm) {
  auto seg = rt::ShmSegment::open(shm, false);
  EXPECT_TRUE(seg.ok()) << seg.error();
  return seg ? rt::snapshotTelemetry(*seg) : rt::TelemetrySnapshot{};
}

TEST(Driftctl, StatusWatchAndStatsDescribeTheRunningDaemon) {
  Daemon d("ctl-status");
  ASSERT_TRUE(d.waitMoving()) << d.log();

  const RunResult st = d.ctl({"status"});
  ASSERT_EQ(st.code, 0) << st.out << st.err;
  EXPECT_NE(st.out.find("pid " + std::to_string(d.pid()) + " (running"), std::string::npos)
      << st.out;
  for (const char* line :
       {"state      active", "lateness   p50", "delays     last", "chunks", "published"}) {
    EXPECT_NE(st.out.find(line), std::string::npos) << "missing '" << line << "' in\n" << st.out;
  }
  EXPECT_NE(st.out.find("j0 "), std::string::npos) << st.out;  // no names without --config
  const RunResult named = d.ctl({"--config", d.config(), "--shm-name", d.shm(), "status"});
  ASSERT_EQ(named.code, 0) << named.err;
  EXPECT_NE(named.out.find("shoulder_pan"), std::string::npos) << named.out;

  const RunResult w = d.ctl({"watch", "--interval", "0.3", "--count", "2"});
  ASSERT_EQ(w.code, 0) << w.err;
  size_t screens = 0;
  for (size_t at = w.out.find("state      "); at != std::string::npos;
       at = w.out.find("state      ", at + 1))
    ++screens;
  EXPECT_EQ(screens, 2U) << w.out;

  const RunResult js = d.ctl({"stats", "--json"});
  ASSERT_EQ(js.code, 0) << js.err;
  EXPECT_EQ(jsonNumber(js.out, "owner_pid").value_or(-1), d.pid());
  EXPECT_EQ(jsonString(js.out, "lifecycle").value_or(""), "active");
  EXPECT_GT(jsonNumber(js.out, "ticks").value_or(0), 0);
  EXPECT_GE(jsonNumber(js.out, "chunks_adopted").value_or(0), 1);
  EXPECT_GT(jsonNumber(js.out, "samples", "\"lateness_us\"").value_or(0), 0);
  // The JSON agrees with the segment itself (counters only grow).
  const rt::TelemetrySnapshot s = snapshot(d.shm());
  EXPECT_GE(s.ticks, static_cast<uint64_t>(jsonNumber(js.out, "ticks").value_or(0)));

  const auto code = d.stop(SIGTERM);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  // The daemon is gone: driftctl says so with its own exit code.
  const RunResult gone = d.ctl({"status"});
  EXPECT_EQ(gone.code, 3) << gone.out << gone.err;
}

TEST(Driftctl, EstopLatchesAndResetClears) {
  Daemon d("ctl-estop");
  ASSERT_TRUE(d.waitMoving()) << d.log();

  // reset while active: driftd validates and refuses it.
  const RunResult early = d.ctl({"reset"});
  EXPECT_EQ(early.code, 5) << early.out << early.err;
  EXPECT_EQ(snapshot(d.shm()).resets, 0U);

  const RunResult e = d.ctl({"estop"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  EXPECT_NE(e.out.find("e-stop latched"), std::string::npos) << e.out;
  rt::TelemetrySnapshot s = snapshot(d.shm());
  EXPECT_EQ(s.lifecycle, rt::Lifecycle::kFault);
  EXPECT_EQ(s.fault, rt::FaultCode::kEstop);
  EXPECT_EQ(s.faults, 1U);
  // The e-stop latches: it stays in fault (no chunk is executed) until reset.
  ASSERT_TRUE(waitFor([&] { return snapshot(d.shm()).ticks > s.ticks + 100; }, 60.0));
  s = snapshot(d.shm());
  EXPECT_EQ(s.lifecycle, rt::Lifecycle::kFault);
  EXPECT_EQ(s.current_seq, 0U);
  const RunResult st = d.ctl({"status"});
  EXPECT_NE(st.out.find("fault estop"), std::string::npos) << st.out;

  const RunResult r = d.ctl({"reset"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  s = snapshot(d.shm());
  EXPECT_EQ(s.lifecycle, rt::Lifecycle::kActive);
  EXPECT_EQ(s.fault, rt::FaultCode::kNone);
  EXPECT_EQ(s.resets, 1U);
  EXPECT_TRUE(d.waitLog("e-stop requested through the mailbox")) << d.log();
  EXPECT_TRUE(d.waitLog("fault latched: estop")) << d.log();
  EXPECT_TRUE(d.waitLog("lifecycle: fault -> active")) << d.log();

  // The e-stop latched a fault during the run: exit 3 although it was reset and the run ended
  // in the safe stop (docs/operations.md, "Exit status").
  const auto code = d.stop(SIGTERM);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 3) << d.log();
}

TEST(Driftctl, AMailboxLeftTakenByADeadRequesterIsFreedByTheDaemon) {
  Daemon d("ctl-stale");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  {
    // What a driftctl killed between its CAS and its mailbox_seq increment leaves behind.
    auto seg = rt::ShmSegment::open(d.shm(), true);
    ASSERT_TRUE(seg.ok()) << seg.error();
    seg->header()->mailbox_cmd.store(static_cast<uint32_t>(rt::MailboxCommand::kReset));
  }
  const RunResult e = d.ctl({"estop", "--timeout", "30"});
  ASSERT_EQ(e.code, 0) << e.out << e.err << d.log();
  EXPECT_EQ(snapshot(d.shm()).fault, rt::FaultCode::kEstop);
  EXPECT_TRUE(d.waitLog("a driftctl died mid-request")) << d.log();
}

TEST(Driftctl, DumpChunkPrintsTheExecutedChunkAsCsv) {
  Daemon d("ctl-dump");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const RunResult r = d.ctl({"--config", d.config(), "--shm-name", d.shm(), "dump-chunk"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line.rfind("# driftctl dump-chunk", 0), 0U) << r.out;
  const size_t rows_at = line.find(" rows ");
  ASSERT_NE(rows_at, std::string::npos);
  const int rows = std::stoi(line.substr(rows_at + 6));
  EXPECT_GE(rows, 1);
  EXPECT_LE(rows, 40);
  std::getline(in, line);
  EXPECT_EQ(line, "# mask 1,1,1,1,1,1");
  std::getline(in, line);
  EXPECT_EQ(line,
            "step,row,committed,executing,shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,"
            "wrist_3");
  // Joint limits of config/sim.yaml: every commanded row must be inside them.
  const double lo[6] = {-2.9, -2.0, -2.8, -2.8, -2.8, -3.0};
  int n = 0, executing = 0;
  int64_t prev_step = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');)
      f.push_back(c);
    ASSERT_EQ(f.size(), 10U) << line;
    const int64_t step = std::stoll(f[0]);
    if (n > 0) {
      EXPECT_EQ(step, prev_step + 1);
    }
    prev_step = step;
    EXPECT_EQ(std::stoi(f[1]), n);
    executing += std::stoi(f[3]);
    for (int j = 0; j < 6; ++j) {
      const double v = std::stod(f[4 + j]);
      EXPECT_TRUE(std::isfinite(v));
      EXPECT_GE(v, lo[j]);
      EXPECT_LE(v, -lo[j]);
    }
    ++n;
  }
  EXPECT_EQ(n, rows);
  EXPECT_LE(executing, 1);  // the current step is marked once (if it is still in the chunk)
}

TEST(Driftctl, PlotWritesThreePngs) {
  Daemon d("ctl-plot");
  ASSERT_TRUE(d.waitMoving()) << d.log();
  const std::string out = d.dir().file("plots");
  const RunResult r = d.ctl({"plot", "--out", out, "--window", "0.5"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  for (const char* f : {"lateness_hist.png", "delays.png", "joints.png"}) {
    const std::string png = readFile(out + "/" + f);
    ASSERT_GT(png.size(), 1000U) << f;
    EXPECT_EQ(png.substr(1, 3), "PNG") << f;
  }
}

TEST(Driftctl, UsageErrorsAreReported) {
  const RunResult none = run({driftctlPath()});
  EXPECT_EQ(none.code, 2);
  const RunResult bad = run({driftctlPath(), "frobnicate"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("unknown command 'frobnicate'"), std::string::npos) << bad.err;
  const RunResult missing = run({driftctlPath(), "--shm-name", "/drift-ops-none", "status"});
  EXPECT_EQ(missing.code, 3);
  EXPECT_NE(missing.err.find("is driftd running?"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace drift::ops_test
