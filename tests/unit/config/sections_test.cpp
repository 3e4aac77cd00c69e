// Malformed input for the loader and the sections config/ parses for their owners (hal.can,
// hal.dds, policy.builtin, policy.external, policy.features, cameras): every error names the
// file, the line of the offending key and its key path.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "config/config.hpp"
#include "config/yaml_load.hpp"
#include "tests/support/test_config.hpp"

namespace drift::config {
namespace {

int lineOf(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  if (at == std::string::npos) return 0;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

std::string withPolicy(const std::string& policy, const std::string& extra = "") {
  std::string y = test::smallConfigYaml();
  return y.substr(0, y.find("policy:")) + extra + policy;
}

struct Bad {
  std::string yaml;
  std::string key_path;  // "s.yaml:LINE:COL: key_path: ..."
  std::string line_of;   // text on the line the message must name
  std::string cause;
};

void expectRejected(const Bad& b) {
  auto r = parseConfig(b.yaml, "s.yaml");
  ASSERT_FALSE(r.ok()) << b.yaml;
  const std::string want = "s.yaml:" + std::to_string(lineOf(b.yaml, b.line_of)) + ":";
  EXPECT_EQ(r.error().rfind(want, 0), 0U) << r.error() << "\nwant prefix " << want;
  EXPECT_NE(r.error().find(": " + b.key_path + ": "), std::string::npos) << r.error();
  EXPECT_NE(r.error().find(b.cause), std::string::npos) << r.error();
}

const std::string kCamera = "cameras:\n  - {name: front, source: {type: pattern}}\n";

TEST(ConfigSections, PolicyBuiltinMalformed) {
  const std::string head = "policy:\n  source: builtin\n  builtin:\n    planner: scripted\n";
  const Bad cases[] = {
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n    stratgy: blend\n"),
       "policy.builtin.stratgy", "stratgy", "unknown key 'stratgy'"},
      {withPolicy(head + "    scene: {goals: [[0, 0, 5]]}\n"), "policy.builtin.scene.goals[0]",
       "[[0, 0, 5]]", "goal position of joint 'c' is outside its limits"},
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n    delay: {window: 0}\n"),
       "policy.builtin.delay.window", "window: 0", "must be in [1, 4096]"},
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n    priority: 90\n"),
       "policy.builtin.priority", "priority: 90", "below rt.priority"},
      {withPolicy(head +
                  "    scene: {goals: [[0, 0, 0]]}\n    inject_latency: {mode: fixed, stepz: 1}\n"),
       "policy.builtin.inject_latency.stepz", "stepz", "unknown key 'stepz'"},
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n    governor: {on_excess: stop}\n"),
       "policy.builtin.governor.on_excess", "on_excess: stop", "hold"},
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n    governor: {slow_max_factor: 0.5}\n"),
       "policy.builtin.governor.slow_max_factor", "slow_max_factor", "must be in [1, 64]"},
      {withPolicy("policy:\n  source: builtin\n  builtin:\n    model: {weights: h.safetensors, "
                  "stats: s.json, dtype: fp16}\n    scene: {goals: [[0, 0, 0]]}\n"),
       "policy.builtin.model.dtype", "dtype: fp16", "'fp16' is not one of: f32, bf16"},
      // Features that feed the head with a planner that ignores them.
      {withPolicy(head + "    scene: {goals: [[0, 0, 0]]}\n  features: {source: shm}\n", kCamera),
       "policy.builtin.planner", "planner: scripted", "ignores features"},
  };
  for (const auto& b : cases)
    expectRejected(b);
  auto missing = parseConfig(withPolicy("policy: {source: builtin}\n"), "s.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("no policy.builtin section"), std::string::npos);
}

TEST(ConfigSections, PolicyBuiltinIsTyped) {
  auto c = parseConfig(withPolicy("policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
                                  "    scene: {goals: [[0.5, 0, 0]]}\n    strategy: blend\n"
                                  "    delay: {method: quantile, quantile: 0.9}\n"
                                  "    governor: {on_excess: slow, max_offset_steps: 7}\n"),
                       "/cfg/s.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  ASSERT_TRUE(c->policy.builtin);
  EXPECT_EQ(c->policy.builtin->planner, "scripted");
  EXPECT_EQ(c->policy.builtin->strategy, HandoffStrategy::kBlend);
  EXPECT_EQ(c->policy.builtin->delay.method, DelayMethod::kQuantile);
  EXPECT_DOUBLE_EQ(c->policy.builtin->delay.quantile, 0.9);
  EXPECT_EQ(c->policy.builtin->governor.on_excess, GovernorPolicy::kSlow);
  EXPECT_EQ(c->policy.builtin->governor.max_offset_steps, 7);
  EXPECT_DOUBLE_EQ(c->policy.builtin->governor.slow_max_factor, 4.0);
  ASSERT_EQ(c->policy.builtin->scene.goals.size(), 1U);
  EXPECT_DOUBLE_EQ(c->policy.builtin->scene.goals[0][0], 0.5);
  EXPECT_EQ(c->policy.builtin->features.kind, FeatureSourceKind::kSim);
}

TEST(ConfigSections, PolicyBuiltinHeadDType) {
  const auto parse = [](const std::string& model) {
    return parseConfig(withPolicy("policy:\n  source: builtin\n  builtin:\n    model: {weights: "
                                  "h.safetensors, stats: s.json" +
                                  model + "}\n    scene: {goals: [[0.5, 0, 0]]}\n"),
                       "/cfg/s.yaml");
  };
  auto def = parse("");
  ASSERT_TRUE(def.ok()) << def.error();
  EXPECT_EQ(def->policy.builtin->head_dtype, HeadDType::kF32);
  auto bf16 = parse(", dtype: bf16");
  ASSERT_TRUE(bf16.ok()) << bf16.error();
  EXPECT_EQ(bf16->policy.builtin->head_dtype, HeadDType::kBf16);
  auto f32 = parse(", dtype: f32");
  ASSERT_TRUE(f32.ok()) << f32.error();
  EXPECT_EQ(f32->policy.builtin->head_dtype, HeadDType::kF32);
}

TEST(ConfigSections, PolicyExternalHasNoKeys) {
  expectRejected({withPolicy("policy:\n  source: external\n  external:\n    lease_timeout_s: 2\n"),
                  "policy.external.lease_timeout_s", "lease_timeout_s", "unknown key"});
  expectRejected({withPolicy("policy:\n  source: external\n  external: [1]\n"), "policy.external",
                  "external: [1]", "must be a map"});
  auto ok = parseConfig(withPolicy("policy:\n  source: external\n  external: {}\n"), "s.yaml");
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_TRUE(ok->policy.external.has_value());
}

TEST(ConfigSections, PolicyFeaturesMalformed) {
  const Bad cases[] = {
      {withPolicy(
           "policy:\n  source: external\n  features:\n    source: sim\n    image_tokns: 2\n"),
       "policy.features.image_tokns", "image_tokns", "unknown key"},
      {withPolicy("policy:\n  source: external\n  features:\n    source: shm\n"
                  "    max_tokens: 0\n",
                  kCamera),
       "policy.features.max_tokens", "max_tokens: 0", "must be in [1, 4096]"},
      {withPolicy("policy:\n  source: external\n  features:\n    source: shm\n"), "policy.features",
       "    source: shm", "needs cameras"},
      {withPolicy("policy:\n  source: external\n  features:\n    source: dds\n"
                  "    dds: {domain: 300}\n",
                  kCamera),
       "policy.features.dds.domain", "domain: 300", "must be in [0, 230]"},
      {withPolicy("policy:\n  source: external\n  features: {source: vlm}\n"),
       "policy.features.source", "source: vlm", "'vlm' is not one of"},
  };
  for (const auto& b : cases)
    expectRejected(b);
}

TEST(ConfigSections, CamerasMalformedAndAgainstTheBoards) {
  const std::string shm = "policy:\n  source: external\n  features: {source: shm}\n";
  const Bad cases[] = {
      {withPolicy(shm, "cameras:\n  - {name: a, source: {type: pattern}, fsp: 30}\n"),
       "cameras[0].fsp", "fsp", "unknown key 'fsp'"},
      {withPolicy(shm, "cameras:\n  - name: a\n    source: {type: v4l2}\n"), "cameras[0].source",
       "source: {type: v4l2}", "missing required key 'device'"},
      {withPolicy(shm,
                  "cameras:\n  - {name: a, source: {type: pattern}}\n"
                  "  - {name: a, source: {type: pattern}, fps: 5}\n"),
       "cameras[1].name", "fps: 5", "already used by cameras[0]"},
      // The observation board holds one RGB size for every camera.
      {withPolicy(shm,
                  "cameras:\n  - {name: a, source: {type: pattern}}\n"
                  "  - {name: b, source: {type: pattern}, preprocess: {width: 64, height: 64}}\n"),
       "cameras[1].preprocess", "{width: 64", "another preprocess size"},
      {withPolicy(shm,
                  "cameras:\n  - {name: a, source: {type: pattern}, preprocess: {rgb: false}}\n"),
       "cameras[0].preprocess.rgb", "rgb: false", "must be true"},
  };
  for (const auto& b : cases)
    expectRejected(b);
}

std::string canYaml() {
  std::ifstream in(test::sourceDir() + "/config/can-mit.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string edit(std::string y, const std::string& from, const std::string& to) {
  const size_t at = y.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) y.replace(at, from.size(), to);
  return y;
}

TEST(ConfigSections, HalCanMalformed) {
  const std::string y = canYaml();
  const Bad cases[] = {
      {edit(y, "    damp_kd: 1.0\n    bus_off", "    damp_kd: 1.0\n    dampkd: 2\n    bus_off"),
       "hal.can.dampkd", "dampkd", "unknown key 'dampkd'"},
      {edit(y, "{joint: j5, bus: bus1, id: 5, protocol: mit, model: ak70-10}",
            "{joint: j5, bus: bus1, id: 5, protocol: mit, model: ak70-11}"),
       "hal.can.motors[4].model", "model: ak70-11", "unknown motor model 'ak70-11'"},
      {edit(y, "{joint: j6, bus: bus1, id: 6,", "{joint: j6, bus: bus1, id: 5,"),
       "hal.can.motors[5].id", "{joint: j6,", "id 5 is used twice on bus 'bus1'"},
      {edit(y, "{name: j7, position_limits: [-2.8, 2.8]", "{name: j7, position_limits: [-20, 20]"),
       "hal.can.motors[6]", "{joint: j7,", "outside the position range of model 'ak70-10'"},
      {edit(y, "ticks_per_step: 10 ", "ticks_per_step: 20 "), "hal.can.buses[0]",
       "{name: bus0, interface", "over capacity"},
  };
  for (const auto& b : cases)
    expectRejected(b);
  // Parsed whenever present: a broken hal.can fails a file whose hal.type is sim.
  expectRejected({edit(edit(y, "  type: can", "  type: sim"), "    reply_timeout_ms: 20",
                       "    reply_timeout: 20"),
                  "hal.can.reply_timeout", "reply_timeout: 20", "unknown key"});
}

// The exact lock-step delay holds the RT loop: a simulated robot only, never a real HAL.
TEST(ConfigSections, SimStepsLatencyOnlyForSimulatedRobots) {
  const std::string scripted =
      "policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
      "    scene: {goals: [[0, 0, 0, 0, 0, 0, 0]]}\n"
      "    inject_latency: {mode: sim_steps, steps: 4}\n";
  std::string can = canYaml();
  can = can.substr(0, can.find("policy:")) + scripted;
  expectRejected(
      {can, "policy.builtin.inject_latency.mode", "mode: sim_steps", "never for hal.type 'can'"});
  auto sim =
      parseConfig(withPolicy("policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
                             "    scene: {goals: [[0, 0, 0]]}\n    strategy: synchronous\n"
                             "    trigger: {mode: period, period_steps: 5}\n"
                             "    inject_latency: {mode: sim_steps, steps: 4}\n"),
                  "s.yaml");
  ASSERT_TRUE(sim.ok()) << sim.error();
  EXPECT_TRUE(sim->policy.builtin->latency.lockstep());
  EXPECT_EQ(sim->policy.builtin->latency.lockstepSteps(), 4U);
  EXPECT_EQ(sim->policy.builtin->strategy, HandoffStrategy::kSynchronous);
  const std::string head =
      "policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
      "    scene: {goals: [[0, 0, 0]]}\n";
  expectRejected({withPolicy(head + "    inject_latency: {mode: sim_steps, steps: 2.5}\n"),
                  "policy.builtin.inject_latency.steps", "steps: 2.5", "whole number"});
  // A synchronous chunk runs period_steps rows of one chunk (horizon 16 here).
  expectRejected({withPolicy(head + "    strategy: synchronous\n"
                                    "    trigger: {mode: period, period_steps: 17}\n"),
                  "policy.builtin.trigger.period_steps", "period_steps: 17", "at most"});
}

TEST(ConfigSections, HalDdsMalformedAndQos) {
  const std::string sim = test::smallConfigYaml();
  auto withDds = [&](const std::string& dds) {
    return edit(sim, "  sim: {seed: 3", dds + "  sim: {seed: 3");
  };
  const Bad cases[] = {
      {withDds("  dds:\n    profile: drift_native\n    domain_id: 231\n"), "hal.dds.domain_id",
       "domain_id: 231", "must be in [0, 230]"},
      {withDds("  dds:\n    profile: ros2_control\n    unitree: {mode_pr: 1}\n"), "hal.dds.unitree",
       "unitree: {", "only valid with a unitree_* profile"},
      {withDds("  dds:\n    profile: drift_native\n    qos:\n      command: {depth: 0}\n"),
       "hal.dds.qos.command.depth", "depth: 0", "must be in [1, 1000]"},
      {withDds(
           "  dds:\n    profile: drift_native\n    qos:\n      state: {relability: reliable}\n"),
       "hal.dds.qos.state.relability", "relability", "unknown key"},
  };
  for (const auto& b : cases)
    expectRejected(b);
  auto ok = parseConfig(
      withDds("  dds:\n    profile: drift_native\n    qos:\n      command: {reliability: reliable, "
              "depth: 3}\n"),
      "s.yaml");
  ASSERT_TRUE(ok.ok()) << ok.error();
  ASSERT_TRUE(ok->hal.dds);
  EXPECT_EQ(ok->hal.dds->command_qos,
            (DdsQos{DdsReliability::kReliable, 3, DdsDurability::kVolatile}));
  EXPECT_EQ(ok->hal.dds->state_qos, defaultDdsQos(DdsQosProfile::kState));
}

TEST(ConfigLoader, DuplicateKeysAtAnyDepthNameBothLines) {
  std::string y = test::smallConfigYaml();
  y = edit(y, "rates: {action_hz: 50, ticks_per_step: 10}",
           "rates:\n  action_hz: 50\n  ticks_per_step: 10\n  action_hz: 100");
  auto r = parseConfig(y, "s.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "s.yaml:" + std::to_string(lineOf(y, "action_hz: 100")) +
                           ":3: rates.action_hz: duplicate key 'action_hz' (first at line " +
                           std::to_string(lineOf(y, "action_hz: 50")) + ")");
  // Inside a list of maps, and inside a flow map.
  expectRejected({edit(test::smallConfigYaml(), "{name: c, position_limits",
                       "{name: c, kd: 1.0, position_limits"),
                  "robot.joints[2].kd", "{name: c,", "duplicate key 'kd'"});
  expectRejected({test::smallConfigYaml() + "telemetry:\n  delay_log: 8\ntelemetry: {}\n",
                  "telemetry", "telemetry: {}", "duplicate key 'telemetry'"});
}

TEST(ConfigLoader, ExactlyOneDocument) {
  const std::string y = test::smallConfigYaml();
  auto two = parseConfig(y + "---\nrobot: {}\n", "s.yaml");
  ASSERT_FALSE(two.ok());
  EXPECT_EQ(two.error().rfind("s.yaml:" + std::to_string(lineOf(y + "---\n", "---")) + ":1: ", 0),
            0U)
      << two.error();
  EXPECT_NE(two.error().find("a second YAML document"), std::string::npos);
  auto empty_second = parseConfig(y + "---\n", "s.yaml");
  ASSERT_FALSE(empty_second.ok());
  // A leading "---" and a closing "..." still make one document.
  EXPECT_TRUE(parseConfig("---\n" + y + "...\n", "s.yaml").ok());
}

TEST(ConfigLoader, AliasBombIsRefused) {
  std::string y = test::smallConfigYaml() + "x0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
  for (int i = 1; i < 8; ++i) {
    const std::string p = "*a" + std::to_string(i - 1);
    y += "x" + std::to_string(i) + ": &a" + std::to_string(i) + " [" + p + ", " + p + ", " + p +
         ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + "]\n";
  }
  auto r = parseConfig(y, "s.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("aliases expand too far"), std::string::npos) << r.error();
}

TEST(ConfigLoader, OnlyRegularFilesUpToTheCap) {
  const std::string dir = "/tmp/drift-cfgload-" + std::to_string(getpid());
  ::mkdir(dir.c_str(), 0700);
  const std::string fifo = dir + "/fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A FIFO with no writer would block open() and read() forever: refused before either.
  auto f = loadConfig(fifo);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.error(), "config file '" + fifo + "' is a FIFO, not a regular file");
  auto z = loadConfig("/dev/zero");
  ASSERT_FALSE(z.ok());
  EXPECT_EQ(z.error(), "config file '/dev/zero' is a character device, not a regular file");
  auto d = loadConfig(dir);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("is a directory"), std::string::npos);
  const std::string big = dir + "/big.yaml";
  {
    std::ofstream out(big);
    out << test::smallConfigYaml();
    out << "# " << std::string(kMaxConfigBytes, 'x') << "\n";
  }
  auto b = loadConfig(big);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("at most " + std::to_string(kMaxConfigBytes)), std::string::npos)
      << b.error();
  const std::string ok = dir + "/ok.yaml";
  { std::ofstream(ok) << test::smallConfigYaml(); }
  EXPECT_TRUE(loadConfig(ok).ok());
  auto missing = loadConfig(dir + "/none.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("No such file"), std::string::npos);
  for (const auto& p : {fifo, big, ok})
    ::unlink(p.c_str());
  ::rmdir(dir.c_str());
}

TEST(ConfigLoader, CpusMustExistOnThisMachine) {
  const std::vector<int> online = onlineCpus();
  ASSERT_FALSE(online.empty());
  const int absent = online.back() + 1;
  const std::string y = test::smallConfigYaml() + "rt:\n  cpus: [" + std::to_string(online[0]) +
                        ", " + std::to_string(absent) + "]\n";
  auto r = parseConfig(y, "s.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "s.yaml:" + std::to_string(lineOf(y, "cpus:")) + ":9: rt.cpus: CPU " +
                           std::to_string(absent) + " does not exist on this machine (online: " +
                           describeCpus(online) + ")");
  EXPECT_TRUE(parseConfig(test::smallConfigYaml() + "rt: {cpus: [" + std::to_string(online[0]) +
                              "], nonrt_cpus: [" + std::to_string(online.back()) + "]}\n",
                          "s.yaml")
                  .ok());
  expectRejected({test::smallConfigYaml() + "rt: {nonrt_cpus: [0, 0]}\n", "rt.nonrt_cpus",
                  "nonrt_cpus", "CPU 0 is listed twice"});
  EXPECT_EQ(describeCpus({0, 1, 2, 3, 6, 8, 9}), "0-3,6,8-9");
}

TEST(ConfigLoader, KeyValuesHoldEveryLeafPath) {
  auto c = parseConfig(test::smallConfigYaml() +
                           "cameras:\n  - {name: a, source: {type: pattern}, fps: 15}\n"
                           "logging: {}\n",
                       "s.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->key_values.at("cameras[0].fps"), "15");
  EXPECT_EQ(c->key_values.at("cameras[0].source.type"), "pattern");
  EXPECT_EQ(c->key_values.at("robot.joints[2].position_limits[1]"), "1.0");
  EXPECT_EQ(c->key_values.at("queue.horizon"), "16");
  EXPECT_EQ(c->key_values.count("logging"), 0U);  // an empty map is no key
}

}  // namespace
}  // namespace drift::config
