// driftd's log lines as a real process writes them: on a plain stderr (terminal, file) each
// line starts with an ISO 8601 wall-clock stamp with milliseconds and the UTC offset; when
// $JOURNAL_STREAM names its stderr (systemd), lines carry the "<N>" priority and no stamp.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <ctime>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

std::vector<std::string> logLines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty() && l[0] != ' ') out.push_back(l);  // continuation lines are indented
  }
  return out;
}

// Runs driftd for half a second on the sim config; returns its stderr.
std::string runDriftd(const TempDir& dir, bool journal) {
  const std::string cfg = dir.file("driftd.yaml");
  writeSimConfig(cfg);
  const std::string err = dir.file(journal ? "journal.log" : "plain.log");
  std::map<std::string, std::string> env;
  if (journal) {
    std::ofstream(err).close();  // the child reopens it with O_TRUNC: same device and inode
    struct stat st {};
    EXPECT_EQ(::stat(err.c_str(), &st), 0);
    env["JOURNAL_STREAM"] = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  }
  const Spawned p = spawn({driftdPath(), "--config", cfg, "--shm-name", uniqueShmName("logts"),
                           "--duration", "0.5", "--no-status"},
                          dir.file("out.log"), err, env);
  const auto code = waitExit(p.pid, 120.0);
  if (!code) killHard(p.pid);
  EXPECT_EQ(code.value_or(-1), 0) << readFile(err);
  return readFile(err);
}

TEST(LogTimestamps, PlainStderrLinesStartWithTheWallClock) {
  TempDir dir("logts-plain");
  const int64_t before = static_cast<int64_t>(std::time(nullptr));
  const std::string out = runDriftd(dir, false);
  const auto lines = logLines(out);
  ASSERT_GE(lines.size(), 4U) << out;
  const std::regex re(
      R"(^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})\.\d{3}([+-])(\d{2}):(\d{2}) driftd: .+)");
  for (const std::string& l : lines) {
    std::smatch m;
    ASSERT_TRUE(std::regex_match(l, m, re)) << l;
    // The stamp is this run's wall clock: convert it back to epoch seconds with its offset.
    std::tm tm{};
    tm.tm_year = std::stoi(m[1]) - 1900;
    tm.tm_mon = std::stoi(m[2]) - 1;
    tm.tm_mday = std::stoi(m[3]);
    tm.tm_hour = std::stoi(m[4]);
    tm.tm_min = std::stoi(m[5]);
    tm.tm_sec = std::stoi(m[6]);
    const int64_t offset = (m[7] == "-" ? -1 : 1) * (std::stoi(m[8]) * 3600 + std::stoi(m[9]) * 60);
    const int64_t t = static_cast<int64_t>(timegm(&tm)) - offset;
    // Bounds only: the run lasts about a second, the CI machine may be slow.
    EXPECT_GE(t, before - 1) << l;
    EXPECT_LE(t, before + 600) << l;
  }
  EXPECT_NE(out.find(" driftd: ready"), std::string::npos) << out;
}

TEST(LogTimestamps, JournalLinesCarryThePriorityAndNoStamp) {
  TempDir dir("logts-journal");
  const std::string out = runDriftd(dir, true);
  const auto lines = logLines(out);
  ASSERT_GE(lines.size(), 4U) << out;
  const std::regex re(R"(^<[0-7]>[^<].*)");
  const std::regex stamp(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3})");
  for (const std::string& l : lines) {
    EXPECT_TRUE(std::regex_match(l, re)) << l;
    EXPECT_FALSE(std::regex_search(l, stamp)) << l;
  }
  EXPECT_NE(out.find("<6>ready"), std::string::npos) << out;
}

}  // namespace
}  // namespace drift::ops_test
