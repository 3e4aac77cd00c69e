// Every start-up rejection of a configuration is a --check-config rejection with the same
// message: a table of bad configs runs through `driftd --check-config` and a real
// `driftd --duration 1` start (real processes), and both must refuse it naming file:line and the
// key path. Also the file-type guards (FIFO, device, directory) of both.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "tests/support/process.hpp"
#include "tests/support/test_config.hpp"

namespace drift {
namespace {

std::string driftd() {
  return test::binaryDir() + "/daemon/driftd";
}
std::string tmp(const std::string& name) {
  return "/tmp/drift-cc-" + std::to_string(getpid()) + "-" + name;
}

void replaceOnce(std::string& s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
}

// 1-based line of the first occurrence of `needle` in `text` (0 if absent).
int lineOf(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  if (at == std::string::npos) return 0;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

// The "driftd: error: ..." line of a run's output ("" if none).
std::string errorLine(const std::string& out) {
  const std::string tag = "driftd: error: ";
  const size_t at = out.find(tag);
  if (at == std::string::npos) return "";
  const size_t end = out.find('\n', at);
  return out.substr(at + tag.size(),
                    end == std::string::npos ? std::string::npos : end - at - tag.size());
}

struct Bad {
  std::string name;
  std::string yaml;
  std::string key_path;  // the message carries "file:LINE:COL: key_path"
  std::string line_of;   // the text whose line the message names
  std::string cause;     // and this text
};

std::string canMit() {
  std::string y = test::readFile(test::sourceDir() + "/config/can-mit.yaml");
  std::string out;
  replaceOnce(y, "file: trajectories/can_arm.csv",
              "file: " + test::sourceDir() + "/config/trajectories/can_arm.csv");
  return y;
}

std::vector<Bad> badConfigs() {
  std::vector<Bad> v;
  const std::string sim = test::smallConfigYaml();
  auto edit = [](std::string y, const std::string& from, const std::string& to) {
    replaceOnce(y, from, to);
    return y;
  };
  const std::string can = canMit();
  // hal.can: a bogus key, and every check that needs the motor models and the bus layout.
  v.push_back({"can bogus key",
               edit(can, "    reply_timeout_ms: 20", "    bogus_key: 1\n    reply_timeout_ms: 20"),
               "hal.can.bogus_key", "bogus_key", "unknown key 'bogus_key'"});
  v.push_back({"can limits beyond the motor range",
               edit(can, "{name: j1, position_limits: [-2.5, 2.5]",
                    "{name: j1, position_limits: [-13.0, 13.0]"),
               "hal.can.motors[0]", "{joint: j1,",
               "position limits map outside the position range of model 'ak80-9'"});
  v.push_back({"can duplicate id",
               edit(can, "{joint: j3, bus: bus0, id: 3,", "{joint: j3, bus: bus0, id: 2,"),
               "hal.can.motors[2].id", "{joint: j3,", "id 2 is used twice on bus 'bus0'"});
  v.push_back({"can bus over capacity", edit(can, "ticks_per_step: 10 ", "ticks_per_step: 20 "),
               "hal.can.buses[0]", "{name: bus0, interface", "over capacity"});
  // hal.dds is parsed whenever present, also under hal.type sim.
  v.push_back(
      {"dds bogus key",
       edit(sim, "  sim: {seed: 3", "  dds: {profile: drift_native, bogus: 1}\n  sim: {seed: 3"),
       "hal.dds.bogus", "bogus: 1", "unknown key 'bogus'"});
  v.push_back({"external bogus key",
               edit(sim, "policy: {source: external}",
                    "policy:\n  source: external\n  external: {lease: 2}"),
               "policy.external.lease", "lease: 2", "unknown key 'lease'"});
  v.push_back({"builtin bogus key",
               edit(sim, "policy: {source: external}",
                    "policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
                    "    scene: {goals: [[0, 0, 0]]}\n    bogus: 1"),
               "policy.builtin.bogus", "bogus: 1", "unknown key 'bogus'"});
  v.push_back({"features bogus key",
               edit(sim, "policy: {source: external}",
                    "policy:\n  source: external\n  features: {source: sim, image_token: 3}"),
               "policy.features.image_token", "image_token", "unknown key 'image_token'"});
  v.push_back({"camera bogus key",
               sim + "cameras:\n  - {name: front, source: {type: pattern}, fsp: 30}\n",
               "cameras[0].fsp", "fsp: 30", "unknown key 'fsp'"});
  v.push_back({"camera bad fps",
               sim + "cameras:\n  - {name: front, source: {type: pattern}, fps: -1}\n",
               "cameras[0].fps", "fps: -1", "must be in [0, 1000]"});
  const long ncpu = ::sysconf(_SC_NPROCESSORS_CONF);
  const std::string missing = std::to_string(ncpu + 7);
  v.push_back({"rt.cpus beyond the machine", sim + "rt: {cpus: [0, " + missing + "]}\n", "rt.cpus",
               "cpus: [", "CPU " + missing + " does not exist on this machine"});
  v.push_back({"rt.nonrt_cpus beyond the machine", sim + "rt:\n  nonrt_cpus: [" + missing + "]\n",
               "rt.nonrt_cpus", "nonrt_cpus", "CPU " + missing + " does not exist"});
  v.push_back({"duplicate key",
               edit(sim, "rates: {action_hz: 50, ticks_per_step: 10}",
                    "rates:\n  action_hz: 50\n  ticks_per_step: 10\n  action_hz: 100"),
               "rates.action_hz", "action_hz: 100", "duplicate key 'action_hz'"});
  v.push_back({"duplicate key in a list of maps",
               edit(sim, "{name: b, position_limits", "{name: b, kp: 1.0, position_limits"),
               "robot.joints[1].kp", "{name: b,", "duplicate key 'kp'"});
  v.push_back(
      {"second document", sim + "---\nrobot: {}\n", "<root>", "---", "a second YAML document"});
  return v;
}

TEST(DriftdConfigCheck, EveryStartRejectionIsACheckConfigRejectionWithTheSameMessage) {
  for (const Bad& b : badConfigs()) {
    SCOPED_TRACE(b.name);
    const std::string path = tmp("bad.yaml");
    { std::ofstream(path) << b.yaml; }
    test::Child check({driftd(), "--config", path, "--check-config"}, tmp("check.log"));
    ASSERT_EQ(check.wait(30), 1) << check.output();
    test::Child start(
        {driftd(), "--config", path, "--duration", "1", "--shm-name", test::uniqueShmName("cc")},
        tmp("start.log"));
    ASSERT_EQ(start.wait(30), 1) << start.output();
    const std::string a = errorLine(check.output());
    const std::string s = errorLine(start.output());
    EXPECT_EQ(a, s) << "check-config and start-up disagree";
    const std::string where = path + ":" + std::to_string(lineOf(b.yaml, b.line_of)) + ":";
    EXPECT_EQ(a.rfind(where, 0), 0U) << a << "\nwant prefix " << where;
    EXPECT_NE(a.find(": " + b.key_path + ": "), std::string::npos) << a;
    EXPECT_NE(a.find(b.cause), std::string::npos) << a;
  }
}

TEST(DriftdConfigCheck, TrajectoryOutsideTheLimitsIsRefusedByBoth) {
  const std::string csv = tmp("traj.csv");
  { std::ofstream(csv) << "t,a,b,c\n0.0,0.0,0.0,0.0\n1.0,2.5,0.0,0.0\n2.0,0.0,0.0,0.0\n"; }
  std::string y = test::smallConfigYaml();
  replaceOnce(y, "policy: {source: external}",
              "policy:\n  source: trajectory\n  trajectory: {file: " + csv + "}");
  const std::string path = tmp("traj.yaml");
  { std::ofstream(path) << y; }
  test::Child check({driftd(), "--config", path, "--check-config"}, tmp("tcheck.log"));
  ASSERT_EQ(check.wait(30), 1) << check.output();
  test::Child start(
      {driftd(), "--config", path, "--duration", "1", "--shm-name", test::uniqueShmName("cct")},
      tmp("tstart.log"));
  ASSERT_EQ(start.wait(30), 1) << start.output();
  const std::string a = errorLine(check.output());
  EXPECT_EQ(a, errorLine(start.output()));
  EXPECT_NE(a.find(csv), std::string::npos) << a;
  EXPECT_NE(a.find("joint 'a' is outside its limits"), std::string::npos) << a;
}

TEST(DriftdConfigCheck, AHeadThatDoesNotFitTheQueueIsRefusedByBoth) {
  std::string y = test::readFile(test::sourceDir() + "/config/sim.yaml");
  replaceOnce(y, "horizon: 40 ", "horizon: 32 ");
  replaceOnce(y, "../models/", test::sourceDir() + "/models/");
  replaceOnce(y, "../models/", test::sourceDir() + "/models/");
  const std::string path = tmp("head.yaml");
  { std::ofstream(path) << y; }
  test::Child check({driftd(), "--config", path, "--check-config"}, tmp("hcheck.log"));
  ASSERT_EQ(check.wait(60), 1) << check.output();
  test::Child start(
      {driftd(), "--config", path, "--duration", "1", "--shm-name", test::uniqueShmName("cch")},
      tmp("hstart.log"));
  ASSERT_EQ(start.wait(60), 1) << start.output();
  const std::string a = errorLine(check.output());
  EXPECT_EQ(a, errorLine(start.output()));
  EXPECT_NE(a.find("policy.builtin.model: the head's horizon (40) must equal queue.horizon (32)"),
            std::string::npos)
      << a;
}

TEST(DriftdConfigCheck, NonRegularFilesAreRefusedAtOnce) {
  const std::string fifo = tmp("fifo.yaml");
  ::unlink(fifo.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string dir = tmp("dir.yaml");
  ::mkdir(dir.c_str(), 0700);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {fifo, "is a FIFO"},
      {"/dev/zero", "is a character device"},
      {"/dev/urandom", "is a character device"},
      {dir, "is a directory"}};
  for (const auto& [path, why] : cases) {
    SCOPED_TRACE(path);
    // Without the guard each of these blocks or reads forever; 30 s is only the test's bound.
    test::Child check({driftd(), "--config", path, "--check-config"}, tmp("nr-check.log"));
    ASSERT_EQ(check.wait(30), 1) << check.output();
    test::Child start({driftd(), "--config", path, "--duration", "1"}, tmp("nr-start.log"));
    ASSERT_EQ(start.wait(30), 1) << start.output();
    EXPECT_EQ(errorLine(check.output()), errorLine(start.output()));
    EXPECT_NE(check.output().find(why), std::string::npos) << check.output();
  }
  ::unlink(fifo.c_str());
  ::rmdir(dir.c_str());
}

TEST(DriftdConfigCheck, ShmNameOverrideObeysTheQueueNameRule) {
  const std::string path = tmp("shm-override.yaml");
  { std::ofstream(path) << test::smallConfigYaml(); }
  for (const std::string bad : {"noslash", "/two/slashes", "/"}) {
    SCOPED_TRACE(bad);
    test::Child check({driftd(), "--config", path, "--shm-name", bad, "--check-config"},
                      tmp("so-check.log"));
    ASSERT_EQ(check.wait(30), 1) << check.output();
    test::Child start({driftd(), "--config", path, "--shm-name", bad, "--duration", "1"},
                      tmp("so-start.log"));
    ASSERT_EQ(start.wait(30), 1) << start.output();
    const std::string a = errorLine(check.output());
    EXPECT_EQ(a, errorLine(start.output()));
    EXPECT_NE(a.find("--shm-name '" + bad + "' must look like '/name'"), std::string::npos) << a;
  }
}

}  // namespace
}  // namespace drift
