// driftd with policy.source: builtin — the DrifOv head in the asynchronous worker, with an
// injected inference latency of 3..8 steps, on the simulated robot, as a real process.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>

#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift {
namespace {

std::string tmp(const std::string& name) {
  return "/tmp/drift-worker-" + std::to_string(getpid()) + "-" + name;
}

// config/sim.yaml with the builtin worker instead of the trajectory source.
std::string workerConfig(const std::string& strategy, const std::string& latency) {
  std::string yaml = test::readFile(test::sourceDir() + "/config/sim.yaml");
  const auto p = yaml.find("policy:");
  yaml = yaml.substr(0, p);
  yaml = std::regex_replace(yaml, std::regex("action_hz: 50"), "action_hz: 100");
  yaml = std::regex_replace(yaml, std::regex("ticks_per_step: 20"), "ticks_per_step: 10");
  const std::string model = DRIFT_DEMO_MODEL_DIR;
  yaml +=
      "policy:\n  source: builtin\n  builtin:\n    planner: head\n"
      "    model: {weights: " +
      model + "/head.safetensors, stats: " + model +
      "/stats.json}\n"
      "    scene:\n      goals: [[0.3, -0.3, 0.8, -0.6, 0.2, 0.1], [-0.3, -0.7, 1.2, -0.3, -0.2, "
      "0.4]]\n"
      "      goal_tolerance: 0.05\n"
      "    strategy: " +
      strategy +
      "\n"
      "    delay: {method: max, window: 16, initial_steps: 8}\n"
      "    trigger: {mode: period, period_steps: 2}\n"
      "    inject_latency: " +
      latency + "\n";
  return yaml;
}

TEST(DriftdWorker, DrifOvHeadWithInjectedLatencyHasNoUnderrunsAndZeroSeamsInsidePrefix) {
  const std::string cfg = tmp("drifov.yaml");
  std::ofstream(cfg) << workerConfig("prefix_copy",
                                     "{mode: uniform, min_steps: 3, max_steps: 8, seed: 5}");
  const std::string report = tmp("drifov.json");
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg, "--duration", "30",
                 "--report-json", report, "--shm-name", test::uniqueShmName("worker")},
                tmp("drifov.log"));
  ASSERT_GT(d.pid(), 0);
  ASSERT_EQ(d.wait(120), 0) << d.output();
  const std::string r = test::readFile(report);
  ASSERT_FALSE(r.empty()) << d.output();
  SCOPED_TRACE(r.substr(0, r.find("\"lateness_us\"")) + r.substr(r.find("\"delays\"")));
  EXPECT_GE(test::jsonNumber(r, "chunks_adopted"), 300);
  EXPECT_EQ(test::jsonNumber(r, "underruns"), 0);
  EXPECT_EQ(test::jsonNumber(r, "faults"), 0);
  EXPECT_GE(test::jsonNumber(r, "inside_prefix"), 250);
  EXPECT_EQ(test::jsonNumber(r, "inside_prefix_nonzero"), 0);  // bit-identical rows
  EXPECT_EQ(test::jsonNumber(r, "max_inside_prefix"), 0);
  EXPECT_EQ(test::jsonNumber(r, "prefix_mismatch"), 0);  // the head copied the prefix
  EXPECT_EQ(test::jsonNumber(r, "plan_errors"), 0);
  // 3..8 injected steps plus the head's own time: the estimate lands in between (bounds
  // generous for a loaded 2-core machine).
  EXPECT_GE(test::jsonNumber(r, "d_est"), 3);
  EXPECT_LE(test::jsonNumber(r, "d_est"), 20);
  EXPECT_GT(test::jsonNumber(r, "feature_cache_hits"), 100);  // K/V reused per goal
  EXPECT_NE(r.find("\"planner\":\"drifov-head\""), std::string::npos);
}

// A fixed inference latency of 6 steps against a governor bound of 2 (hold): every completed
// request is held back for its delay. Read live from the shm telemetry block by driftctl (another
// process) while driftd runs, then from the report.
TEST(DriftdWorker, GovernorHoldCountersLiveInTelemetry) {
  const std::string cfg = tmp("governor.yaml");
  std::ofstream(cfg) << workerConfig("prefix_copy", "{mode: fixed, steps: 6}") +
                            "    governor: {on_excess: hold, max_offset_steps: 2}\n";
  const std::string report = tmp("governor.json");
  const std::string shm = test::uniqueShmName("governor");
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg, "--duration", "6",
                 "--report-json", report, "--shm-name", shm, "--no-status"},
                tmp("governor.log"));
  ASSERT_GT(d.pid(), 0);
  const std::string live = test::pollDriftctlStats(
      test::binaryDir(), shm,
      [](const std::string& j) {
        const auto g = j.find("\"governor\":");
        return g != std::string::npos && test::jsonNumber(j.substr(g), "hold") >= 5;
      },
      [&d] { return d.running(); });
  ASSERT_EQ(d.wait(120), 0) << d.output();
  ASSERT_NE(live.find("\"governor\":"), std::string::npos) << live;
  const std::string g = live.substr(live.find("\"governor\":"));
  EXPECT_NE(g.find("\"configured\":true,\"on_excess\":\"hold\",\"mode\":\"hold\""),
            std::string::npos)
      << g;
  EXPECT_EQ(test::jsonNumber(g, "max_offset_steps"), 2);
  EXPECT_EQ(test::jsonNumber(g, "episodes"), 1);
  EXPECT_GE(test::jsonNumber(g, "hold"), 5);
  EXPECT_EQ(test::jsonNumber(g, "hold"), test::jsonNumber(g, "delay_triggers"));
  EXPECT_EQ(test::jsonNumber(g, "slow") + test::jsonNumber(g, "sync"), 0);
  // Nothing was ever published, so nothing covered a request: no prefix to expire.
  EXPECT_EQ(test::jsonNumber(g, "expiry_triggers"), 0);
  EXPECT_NE(g.find("\"last_trigger\":\"delay\""), std::string::npos) << g;
  EXPECT_GE(test::jsonNumber(g, "last_excess_delay_steps"), 6);  // 6 injected + the head's time
  EXPECT_EQ(test::jsonNumber(live, "chunks_adopted"), 0);
  // The report agrees with the worker's own counters.
  const std::string r = test::readFile(report);
  ASSERT_FALSE(r.empty()) << d.output();
  const std::string rg = r.substr(r.find("\"telemetry\":"));
  const std::string tg = rg.substr(rg.find("\"governor\":"));
  const std::string wg = r.substr(r.find("\"worker\":"));
  const std::string wgov = wg.substr(wg.find("\"governor\":"));
  EXPECT_EQ(test::jsonNumber(tg, "hold"), test::jsonNumber(wgov, "hold"));
  EXPECT_EQ(test::jsonNumber(tg, "episodes"), 1);
  EXPECT_GE(test::jsonNumber(tg, "hold"), test::jsonNumber(g, "hold"));
  EXPECT_EQ(test::jsonNumber(r, "chunks_published"), 0);
  EXPECT_NE(d.output().find("governor 'hold' engaged"), std::string::npos) << d.output();
}

TEST(DriftdWorker, MissingModelFailsAtStartWithThePath) {
  std::string yaml = workerConfig("prefix_copy", "{mode: none}");
  yaml = std::regex_replace(yaml, std::regex("head\\.safetensors"), "nope.safetensors");
  const std::string cfg = tmp("nomodel.yaml");
  std::ofstream(cfg) << yaml;
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg, "--shm-name",
                 test::uniqueShmName("nomodel")},
                tmp("nomodel.log"));
  EXPECT_EQ(d.wait(60), 1);
  EXPECT_NE(d.output().find("nope.safetensors"), std::string::npos) << d.output();
}

// A head whose weights hold a NaN (a broken export): driftd refuses to start and names the
// tensor, instead of saying "ready" and rejecting every chunk it plans.
TEST(DriftdWorker, NonFiniteWeightsFailAtStartNamingTheTensor) {
  const std::string model = DRIFT_DEMO_MODEL_DIR;
  std::string bytes = test::readFile(model + "/head.safetensors");
  ASSERT_GT(bytes.size(), 8U);
  uint64_t header_len = 0;
  std::memcpy(&header_len, bytes.data(), 8);  // little-endian u64 (safetensors)
  const std::string header = bytes.substr(8, header_len);
  const std::string name = "\"final_norm.weight\"";
  const auto at = header.find(name);
  ASSERT_NE(at, std::string::npos) << "the demo head has no final_norm";
  const auto offs = header.find("\"data_offsets\":[", at);
  ASSERT_NE(offs, std::string::npos);
  const size_t begin = std::stoul(header.substr(offs + 16));
  ASSERT_NE(header.find("\"dtype\":\"F32\"", at), std::string::npos);
  const float nan = std::nanf("");
  std::memcpy(bytes.data() + 8 + header_len + begin + 4 * 2, &nan, 4);  // element 2
  const std::string dir = tmp("nanmodel");
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/head.safetensors", std::ios::binary) << bytes;
  std::filesystem::copy_file(model + "/stats.json", dir + "/stats.json",
                             std::filesystem::copy_options::overwrite_existing);
  std::string yaml = workerConfig("prefix_copy", "{mode: none}");
  yaml = std::regex_replace(yaml, std::regex(model), dir);
  const std::string cfg = tmp("nanmodel.yaml");
  std::ofstream(cfg) << yaml;
  test::Child d({test::binaryDir() + "/daemon/driftd", "--config", cfg, "--shm-name",
                 test::uniqueShmName("nanmodel")},
                tmp("nanmodel.log"));
  EXPECT_EQ(d.wait(60), 1);
  EXPECT_NE(
      d.output().find("tensor 'final_norm.weight' holds a non-finite value (NaN) at element 2"),
      std::string::npos)
      << d.output();
  EXPECT_EQ(d.output().find("driftd: ready"), std::string::npos) << d.output();
}

// The "delays" object of a report: the measured adoption delays, {"steps":count,...}.
std::string delays(const std::string& report) {
  const auto p = report.find("\"delays\":{");
  if (p == std::string::npos) return {};
  const auto b = p + std::string("\"delays\":{").size();
  return report.substr(b, report.find('}', b) - b);
}

// Runs a real driftd on `yaml` at --sim-speed max for 4 simulated seconds and returns its
// report ("" and a test failure when it does not exit 0 or writes none).
std::string runAtMaxSpeed(const std::string& name, const std::string& yaml) {
  const std::string cfg = tmp(name + ".yaml");
  std::ofstream(cfg) << yaml;
  const std::string report = tmp(name + ".json");
  test::Child d(
      {test::binaryDir() + "/daemon/driftd", "--config", cfg, "--sim-speed", "max",
       "--sim-duration", "4", "--report-json", report, "--shm-name", test::uniqueShmName(name)},
      tmp(name + ".log"));
  EXPECT_GT(d.pid(), 0);
  EXPECT_EQ(d.wait(120), 0) << d.output();
  const std::string r = test::readFile(report);
  EXPECT_FALSE(r.empty()) << d.output();
  return r;
}

// inject_latency sim_steps through a real driftd at --sim-speed max: every chunk is adopted
// exactly `steps` after the observation it was planned from, however fast the loop runs, and the
// run ends after the simulated duration.
TEST(DriftdWorker, SimStepsLatencyIsExactAtMaxSpeed) {
  std::string yaml = workerConfig("prefix_copy", "{mode: sim_steps, steps: 5}");
  yaml = std::regex_replace(yaml, std::regex("trigger: \\{mode: period, period_steps: 2\\}"),
                            "trigger: {mode: adaptive, margin: 2}");
  const std::string r = runAtMaxSpeed("simsteps", yaml);
  ASSERT_FALSE(r.empty());
  SCOPED_TRACE(r.substr(r.find("\"worker\"")));
  const double adopted = test::jsonNumber(r, "chunks_adopted");
  // 400 steps, chunks of H = 40 rows re-planned when 5 + 2 rows are left: about 13 adoptions.
  EXPECT_GE(adopted, 10);
  EXPECT_EQ(delays(r), "\"5\":" + std::to_string(static_cast<int>(adopted)));
  EXPECT_EQ(test::jsonNumber(r, "d_est"), 5);
  EXPECT_EQ(test::jsonNumber(r, "underruns"), 0);
  EXPECT_EQ(test::jsonNumber(r, "overruns"), 0);  // not counted at max speed
  EXPECT_EQ(test::jsonNumber(r, "inside_prefix_nonzero"), 0);
  EXPECT_NE(r.find("\"stop_reason\":\"sim_duration\""), std::string::npos);
  // Checked every 2 ms of wall time: at most that much simulated time late at max speed.
  EXPECT_GE(test::jsonNumber(r, "sim_time_s"), 4.0);
  EXPECT_LT(test::jsonNumber(r, "sim_time_s"), 6.0);
}

// strategy synchronous with a delay of exactly 3 steps: each chunk of n = 10 rows runs, the
// robot holds 3 steps while the next is planned, so a cycle is 13 steps and each chunk but the
// first begins after an underrun.
TEST(DriftdWorker, SynchronousRunsNRowsThenHoldsForTheDelay) {
  std::string yaml = workerConfig("synchronous", "{mode: sim_steps, steps: 3}");
  yaml = std::regex_replace(yaml, std::regex("period_steps: 2"), "period_steps: 10");
  yaml = std::regex_replace(yaml, std::regex("initial_steps: 8"), "initial_steps: 1");
  const std::string r = runAtMaxSpeed("sync", yaml);
  ASSERT_FALSE(r.empty());
  SCOPED_TRACE(r.substr(r.find("\"worker\"")));
  const double adopted = test::jsonNumber(r, "chunks_adopted");
  const double steps = test::jsonNumber(r, "sim_time_s") * 100.0;  // action_hz 100
  // The first chunk is adopted at step 3; then one every 13 steps (the last may be cut short).
  EXPECT_GE(adopted, std::floor((steps - 3.0) / 13.0));
  EXPECT_LE(adopted, std::floor((steps - 3.0) / 13.0) + 1);
  EXPECT_EQ(delays(r), "\"3\":" + std::to_string(static_cast<int>(adopted)));
  EXPECT_EQ(test::jsonNumber(r, "d_est"), 3);  // the sample is the delay from the observation
  EXPECT_GE(test::jsonNumber(r, "underruns"), adopted - 2);
  EXPECT_LE(test::jsonNumber(r, "underruns"), adopted);
  EXPECT_EQ(test::jsonNumber(r, "inside_prefix"), 0);  // never a prefix
  EXPECT_NE(r.find("\"strategy\":\"synchronous\""), std::string::npos);
}

}  // namespace
}  // namespace drift
