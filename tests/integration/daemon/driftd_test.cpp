// driftd as a real process: the default job on the simulated robot, an external writer
// process, bad configs, a second instance on the same segment, and a foreign file at the
// segment's name.
#include <fcntl.h>
#include <sys/mman.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "config/yaml_load.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift {
namespace {

std::string driftd() {
  return test::binaryDir() + "/daemon/driftd";
}
std::string tmp(const std::string& name) {
  return "/tmp/drift-it-" + std::to_string(getpid()) + "-" + name;
}

TEST(Driftd, SimConfigRunsTrajectoryWithZeroUnderruns) {
  const std::string report = tmp("sim.json");
  test::Child d(
      {driftd(), "--config", test::sourceDir() + "/config/sim-trajectory.yaml", "--duration", "3",
       "--report-json", report, "--shm-name", test::uniqueShmName("sim")},
      tmp("sim.log"));
  ASSERT_GT(d.pid(), 0);
  ASSERT_EQ(d.wait(60), 0) << d.output();
  const std::string r = test::readFile(report);
  ASSERT_FALSE(r.empty()) << d.output();
  EXPECT_GT(test::jsonNumber(r, "ticks"), 1500);  // 3 s at 1 kHz, minus a loaded machine
  EXPECT_GE(test::jsonNumber(r, "chunks_adopted"), 5);
  EXPECT_EQ(test::jsonNumber(r, "chunks_adopted"), test::jsonNumber(r, "chunks_published"));
  EXPECT_EQ(test::jsonNumber(r, "underruns"), 0);
  EXPECT_EQ(test::jsonNumber(r, "faults"), 0);
  EXPECT_EQ(test::jsonNumber(r, "nonfinite_blocked"), 0);
  EXPECT_GT(test::jsonNumber(r, "samples"), 1500);  // lateness histogram filled
  EXPECT_NE(r.find("\"safe_stop\":true"), std::string::npos);
  EXPECT_NE(r.find("\"histogram\":{"), std::string::npos);
  EXPECT_LT(test::jsonNumber(r, "max_tracking_error_rad"), 0.1);
  EXPECT_NE(d.output().find("RT environment"), std::string::npos);
}

TEST(Driftd, ExternalWriterProcessDrivesTheQueueAndSigtermStopsSafely) {
  const std::string cfg_path = tmp("ext.yaml");
  // This test is about the external writer, not the overrun fault: a loaded machine that
  // misses 3 deadlines in a row must not latch a fault here (overrun_limit 3 in the base).
  std::string yaml = test::smallConfigYaml();
  yaml.replace(yaml.find("overrun_limit: 3"), 16, "overrun_limit: 1000");
  std::ofstream(cfg_path) << yaml;
  const std::string shm = test::uniqueShmName("ext");
  const std::string report = tmp("ext.json");
  test::Child d({driftd(), "--config", cfg_path, "--report-json", report, "--shm-name", shm},
                tmp("ext.log"));
  ASSERT_GT(d.pid(), 0);
  // Wait for the daemon's segment, then become its writer (as a Python/GPU policy would).
  std::optional<rt::ShmSegment> seg;
  for (int i = 0; i < 500 && !seg; ++i) {
    auto s = rt::ShmSegment::open(shm, true);
    if (s.ok() && s->telemetry()->ticks.load() > 0) seg.emplace(std::move(s.value()));
    usleep(20000);
  }
  ASSERT_TRUE(seg.has_value()) << d.output();
  auto w = rt::ChunkWriter::attach(*seg);
  ASSERT_TRUE(w.ok()) << w.error();
  uint64_t published = 0;
  std::vector<float> rows(16 * 3);
  for (int n = 0; n < 40; ++n) {
    const int64_t k = w->currentStep();
    for (uint32_t i = 0; i < 16; ++i) {
      for (uint32_t j = 0; j < 3; ++j) {
        rows[i * 3 + j] = static_cast<float>(0.2 * std::sin(0.05 * static_cast<double>(k + i)));
      }
    }
    rt::ChunkMeta m;
    m.start_step = k + 1;
    m.obs_step = k;
    if (w->publish(m, rows, 16, {}).ok()) ++published;
    usleep(60000);  // 3 steps at 50 Hz
  }
  EXPECT_EQ(published, 40U);
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg);
  EXPECT_GE(s.adopted, 30U);
  EXPECT_EQ(s.lifecycle, rt::Lifecycle::kActive);
  EXPECT_GE(s.last_delay, 1);  // obs at k, adopted at k + 1 or later
  d.signal(SIGTERM);
  ASSERT_EQ(d.wait(30), 0) << d.output();
  EXPECT_NE(d.output().find("SIGTERM"), std::string::npos);
  EXPECT_NE(test::readFile(report).find("\"safe_stop\":true"), std::string::npos);
}

TEST(Driftd, BadConfigFailsWithKeyAndLine) {
  const std::string cfg_path = tmp("bad.yaml");
  std::string yaml = test::smallConfigYaml();
  yaml.replace(yaml.find("ticks_per_step: 10"), 18, "tick_per_step: 10");
  std::ofstream(cfg_path) << yaml;
  test::Child d({driftd(), "--config", cfg_path}, tmp("bad.log"));
  EXPECT_EQ(d.wait(30), 1);
  const std::string out = d.output();
  EXPECT_NE(out.find("bad.yaml:7:"), std::string::npos) << out;
  EXPECT_NE(out.find("rates"), std::string::npos) << out;
}

TEST(Driftd, CheckConfigAndUsageErrors) {
  test::Child ok({driftd(), "--config", test::sourceDir() + "/config/sim.yaml", "--check-config"},
                 tmp("check.log"));
  EXPECT_EQ(ok.wait(30), 0) << ok.output();
  EXPECT_NE(ok.output().find("is valid"), std::string::npos);
  test::Child bad({driftd(), "--config", "x.yaml", "--duration", "-1"}, tmp("usage.log"));
  EXPECT_EQ(bad.wait(30), 2);
  EXPECT_NE(bad.output().find("--duration"), std::string::npos);
}

TEST(Driftd, AnUnwritableReportPathFailsAtStartUpNamingIt) {
  // Checked before anything starts: no shm segment, no motion, exit 1 within the start-up.
  const std::string shm = test::uniqueShmName("report");
  const std::string missing = tmp("no-such-dir") + "/r.json";
  test::Child d({driftd(), "--config", test::sourceDir() + "/config/sim-trajectory.yaml",
                 "--duration", "30", "--shm-name", shm, "--report-json", missing},
                tmp("report.log"));
  EXPECT_EQ(d.wait(30), 1) << d.output();
  EXPECT_NE(d.output().find("--report-json '" + missing + "'"), std::string::npos) << d.output();
  EXPECT_NE(d.output().find("No such file or directory"), std::string::npos) << d.output();
  EXPECT_EQ(d.output().find("lifecycle:"), std::string::npos) << d.output();
  // A directory as the path.
  test::Child dir({driftd(), "--config", test::sourceDir() + "/config/sim-trajectory.yaml",
                   "--duration", "30", "--shm-name", shm, "--report-json", "/tmp"},
                  tmp("report-dir.log"));
  EXPECT_EQ(dir.wait(30), 1) << dir.output();
  EXPECT_NE(dir.output().find("--report-json '/tmp' is a directory"), std::string::npos)
      << dir.output();
}

TEST(Driftd, EveryShippedConfigIsValid) {
  int checked = 0;
  for (const auto& e : std::filesystem::directory_iterator(test::sourceDir() + "/config")) {
    if (e.path().extension() != ".yaml") continue;
    test::Child c({driftd(), "--config", e.path().string(), "--check-config"},
                  tmp("check-" + e.path().stem().string() + ".log"));
    EXPECT_EQ(c.wait(30), 0) << e.path() << ": " << c.output();
    ++checked;
  }
  EXPECT_GE(checked, 6);
}

TEST(Driftd, TrainedHeadConfigRunsTheAsyncWorker) {
  const std::string report = tmp("drifov.json");
  test::Child d({driftd(), "--config", test::sourceDir() + "/config/sim.yaml", "--duration", "4",
                 "--report-json", report, "--shm-name", test::uniqueShmName("drifov")},
                tmp("drifov.log"));
  ASSERT_EQ(d.wait(90), 0) << d.output();
  const std::string r = test::readFile(report);
  EXPECT_NE(r.find("\"planner\":\"drifov-head\""), std::string::npos);
  EXPECT_GE(test::jsonNumber(r, "chunks_adopted"), 10);
  EXPECT_EQ(test::jsonNumber(r, "underruns"), 0);
  EXPECT_EQ(test::jsonNumber(r, "faults"), 0);
  EXPECT_EQ(test::jsonNumber(r, "inside_prefix_nonzero"), 0);
  EXPECT_EQ(test::jsonNumber(r, "plan_errors"), 0);
}

TEST(Driftd, SecondInstanceOnTheSameSegmentIsRefused) {
  const std::string cfg_path = tmp("dup.yaml");
  std::ofstream(cfg_path) << test::smallConfigYaml();
  const std::string shm = test::uniqueShmName("dup");
  test::Child first({driftd(), "--config", cfg_path, "--shm-name", shm}, tmp("dup1.log"));
  for (int i = 0; i < 500; ++i) {
    auto s = rt::ShmSegment::open(shm, false);
    if (s.ok() && s->telemetry()->ticks.load() > 0) break;
    usleep(20000);
  }
  test::Child second({driftd(), "--config", cfg_path, "--shm-name", shm}, tmp("dup2.log"));
  EXPECT_EQ(second.wait(30), 1);
  EXPECT_NE(second.output().find("belongs to a running driftd"), std::string::npos)
      << second.output();
  first.signal(SIGINT);
  EXPECT_EQ(first.wait(30), 0) << first.output();
}

// A file at the shm name that is not a drift-rt segment: driftd refuses to start, names the
// file, and leaves it exactly as it was (it may be another program's).
TEST(Driftd, ForeignFileAtTheShmNameIsRefusedAndKept) {
  const std::string cfg_path = tmp("foreign.yaml");
  std::ofstream(cfg_path) << test::smallConfigYaml();
  const std::string shm = test::uniqueShmName("foreign");
  const std::string text = "not a drift segment, another program's data\n";
  const int fd = ::shm_open(shm.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::write(fd, text.data(), text.size()), static_cast<ssize_t>(text.size()));
  ::close(fd);
  test::Child d({driftd(), "--config", cfg_path, "--shm-name", shm}, tmp("foreign.log"));
  EXPECT_EQ(d.wait(30), 1) << d.output();
  EXPECT_NE(d.output().find("shm name '" + shm + "' is taken by"), std::string::npos) << d.output();
  EXPECT_NE(d.output().find("rm /dev/shm" + shm), std::string::npos) << d.output();
  const std::string after = test::readFile("/dev/shm" + shm);
  EXPECT_EQ(after, text) << "the foreign file must not be deleted or changed";
  ::shm_unlink(shm.c_str());
}

// With the executor pinned (rt.cpus) and rt.nonrt_cpus not given, every other thread of driftd
// (here the trajectory writer) runs on the CPUs the executor does not use; read from outside,
// in /proc, the way an operator would check it.
TEST(Driftd, PinnedExecutorKeepsTheOtherThreadsOffItsCpu) {
  const std::vector<int> online = config::onlineCpus();
  if (online.size() < 2) GTEST_SKIP() << "needs two online CPUs";
  const int rt_cpu = online.back();
  std::string yaml = test::readFile(test::sourceDir() + "/config/sim-trajectory.yaml");
  const std::string pin = "  cpus: []";
  ASSERT_NE(yaml.find(pin), std::string::npos);
  yaml.replace(yaml.find(pin), pin.size(), "  cpus: [" + std::to_string(rt_cpu) + "]");
  const std::string rel = "file: trajectories/";
  ASSERT_NE(yaml.find(rel), std::string::npos);
  yaml.replace(yaml.find(rel), rel.size(), "file: " + test::sourceDir() + "/config/trajectories/");
  const std::string cfg_path = tmp("pinned.yaml");
  std::ofstream(cfg_path) << yaml;
  test::Child d(
      {driftd(), "--config", cfg_path, "--no-status", "--shm-name", test::uniqueShmName("pinned")},
      tmp("pinned.log"));
  ASSERT_GT(d.pid(), 0);
  for (int i = 0; i < 3000 && d.output().find("driftd: ready") == std::string::npos; ++i) {
    ::usleep(10000);
  }
  ASSERT_NE(d.output().find("driftd: ready"), std::string::npos) << d.output();
  std::vector<int> rest;
  for (int c : online) {
    if (c != rt_cpu) rest.push_back(c);
  }
  std::map<std::string, std::string> allowed;  // thread name -> Cpus_allowed_list
  const std::string task_dir = "/proc/" + std::to_string(d.pid()) + "/task";
  for (const auto& t : std::filesystem::directory_iterator(task_dir)) {
    std::string comm = test::readFile(t.path().string() + "/comm");
    while (!comm.empty() && comm.back() == '\n') {
      comm.pop_back();
    }
    std::istringstream status(test::readFile(t.path().string() + "/status"));
    for (std::string line; std::getline(status, line);) {
      if (line.rfind("Cpus_allowed_list:", 0) == 0) {
        allowed[comm] = line.substr(line.find_first_not_of(" \t", 18));
      }
    }
  }
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(30), 0) << d.output();
  EXPECT_EQ(allowed["drift-exec"], std::to_string(rt_cpu));
  EXPECT_EQ(allowed["drift-traj"], config::describeCpus(rest));
  EXPECT_EQ(allowed["driftd"], config::describeCpus(rest));  // the main thread
  EXPECT_NE(d.output().find("non-RT threads on CPUs " + config::describeCpus(rest)),
            std::string::npos)
      << d.output();
}

}  // namespace
}  // namespace drift
