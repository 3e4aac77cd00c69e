// End to end install: `cmake --install` of this build tree into a staging prefix, the units it
// installs pass `systemd-analyze verify`, and CPack builds a .deb with everything in the
// standard places.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

namespace fs = std::filesystem;

bool executable(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && (st.st_mode & 0111) != 0;
}

// systemd-analyze verify of one unit file. Returns "" on success, else the reason; sets
// `skip` when systemd-analyze cannot run here at all.
std::string verifyUnit(const std::string& unit, std::string& skip) {
  const std::string tool = "/usr/bin/systemd-analyze";
  if (!executable(tool)) {
    skip = "systemd-analyze is not installed (apt-get install systemd)";
    return {};
  }
  // --man=no: the Documentation= pages need not exist on a build machine.
  const RunResult r =
      run({tool, "verify", "--man=no", unit}, 120.0, {{"SYSTEMD_LOG_LEVEL", "notice"}});
  const std::string all = r.out + r.err;
  if (r.code != 0 && (all.find("Failed to initialize manager") != std::string::npos ||
                      all.find("Failed to allocate manager") != std::string::npos)) {
    skip = "systemd-analyze cannot create a manager in this environment: " + all;
    return {};
  }
  if (r.code != 0) return "exit " + std::to_string(r.code) + ": " + all;
  // Unknown or unparsable lines are only warnings for systemd; for us they are errors.
  for (const char* bad : {"Unknown key", "Unknown section", "Failed to parse", "ignoring",
                          "Invalid", "not executable"}) {
    if (all.find(bad) != std::string::npos) return all;
  }
  return {};
}

TEST(Install, StagingPrefixHasEveryFileAndTheUnitsVerify) {
  TempDir stage("install");
  const std::string prefix = stage.file("usr-local");
  const RunResult inst =
      run({DRIFT_OPS_CMAKE, "--install", binaryDir(), "--prefix", prefix, "--component", "driftd"},
          300.0);
  ASSERT_EQ(inst.code, 0) << inst.out << inst.err;

  for (const char* bin : {"bin/driftd", "bin/driftctl", "bin/drift-vision"}) {
    EXPECT_TRUE(executable(prefix + "/" + bin)) << bin;
  }
  for (const char* f :
       {"lib/systemd/system/driftd.service", "lib/systemd/system/driftd@.service",
        "lib/systemd/system/drift-vision.service", "lib/systemd/system/drift-vision@.service",
        "lib/sysusers.d/driftd.conf", "lib/tmpfiles.d/driftd.conf", "etc/driftd/driftd.yaml",
        "etc/driftd/sim-trajectory.yaml", "etc/driftd/trajectories/sim_reach.csv",
        "share/doc/drift-rt/operations.md"}) {
    EXPECT_TRUE(fileExists(prefix + "/" + f)) << f;
  }
  // The units point at the installed binary and config of this prefix.
  const std::string unit = readFile(prefix + "/lib/systemd/system/driftd.service");
  EXPECT_NE(unit.find("ExecStart=" + prefix + "/bin/driftd --config " + prefix +
                      "/etc/driftd/driftd.yaml"),
            std::string::npos)
      << unit;
  EXPECT_EQ(unit.find('@' + std::string("DRIFT_")), std::string::npos) << "unsubstituted";
  const std::string sysusers = readFile(prefix + "/lib/sysusers.d/driftd.conf");
  EXPECT_TRUE(std::regex_search(sysusers, std::regex("(^|\n)u driftd ")));
  EXPECT_TRUE(std::regex_search(sysusers, std::regex("(^|\n)g driftd ")));

  // The installed config is valid, and its segment is group-accessible but not world-readable.
  const std::string conf = prefix + "/etc/driftd/driftd.yaml";
  const RunResult check = run({prefix + "/bin/driftd", "--config", conf, "--check-config"});
  EXPECT_EQ(check.code, 0) << check.out << check.err;
  EXPECT_NE(readFile(conf).find("mode: 0660"), std::string::npos);

  // systemd-analyze verify on exactly what was installed (an instance of the template too).
  const std::string inst_unit = stage.file("driftd@sim.service");
  fs::copy_file(prefix + "/lib/systemd/system/driftd@.service", inst_unit);
  const std::string vis_inst_unit = stage.file("drift-vision@sim.service");
  fs::copy_file(prefix + "/lib/systemd/system/drift-vision@.service", vis_inst_unit);
  std::string skip;
  for (const std::string& u : {prefix + "/lib/systemd/system/driftd.service", inst_unit,
                               prefix + "/lib/systemd/system/drift-vision.service",
                               vis_inst_unit}) {
    const std::string err = verifyUnit(u, skip);
    if (!skip.empty()) GTEST_SKIP() << skip;
    EXPECT_EQ(err, "") << u;
  }
  // The check is real: a broken unit fails it.
  const std::string broken = stage.file("broken.service");
  {
    std::string text = unit;
    text.replace(text.find("Type=notify"), 11, "Type=notifyy");
    std::ofstream(broken) << text;
  }
  EXPECT_NE(verifyUnit(broken, skip), "");
}

TEST(Install, CpackBuildsADebWithTheServiceFiles) {
  if (!executable("/usr/bin/dpkg-deb"))
    GTEST_SKIP() << "dpkg-deb not installed (apt-get install dpkg)";
  TempDir out("deb");
  const RunResult pack = run({DRIFT_OPS_CPACK, "-G", "DEB", "--config",
                              binaryDir() + "/CPackConfig.cmake", "-B", out.path()},
                             600.0);
  ASSERT_EQ(pack.code, 0) << pack.out << pack.err;
  std::string deb;
  for (const auto& e : fs::directory_iterator(out.path()))
    if (e.path().extension() == ".deb") deb = e.path().string();
  ASSERT_FALSE(deb.empty()) << pack.out;

  const RunResult list = run({"/usr/bin/dpkg-deb", "-c", deb});
  ASSERT_EQ(list.code, 0) << list.err;
  for (const char* f :
       {"./usr/bin/driftd", "./usr/bin/driftctl", "./usr/bin/drift-vision",
        "./usr/lib/systemd/system/driftd.service",
        "./usr/lib/systemd/system/drift-vision.service",
        "./usr/lib/systemd/system/driftd@.service", "./usr/lib/sysusers.d/driftd.conf",
        "./usr/lib/tmpfiles.d/driftd.conf", "./etc/driftd/driftd.yaml", "./etc/driftd/sim-trajectory.yaml",
        "./usr/share/doc/drift-rt/operations.md"}) {
    EXPECT_NE(list.out.find(std::string(f) + "\n"), std::string::npos) << f << " in\n" << list.out;
  }
  EXPECT_EQ(list.out.find("./usr/etc"), std::string::npos) << list.out;

  const RunResult info = run({"/usr/bin/dpkg-deb", "-I", deb});
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("Package: drift-rt"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("conffiles"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("postinst"), std::string::npos) << info.out;
  // The packaged unit runs the packaged binary.
  TempDir x("deb-x");
  ASSERT_EQ(run({"/usr/bin/dpkg-deb", "-x", deb, x.path()}).code, 0);
  const std::string unit = readFile(x.file("usr/lib/systemd/system/driftd.service"));
  EXPECT_NE(unit.find("ExecStart=/usr/bin/driftd --config /etc/driftd/driftd.yaml"),
            std::string::npos)
      << unit;
}

}  // namespace
}  // namespace drift::ops_test
