#pragma once
// The scheduling of a process's threads as the kernel reports it in /proc, for tests that check
// which policy and priority a thread (ours or a library's) really got.

#include <sys/types.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <system_error>

namespace drift::test {

struct TaskSched {
  int policy = -1;
  int priority = -1;
};

// comm -> scheduling of every thread of `pid` with that name (policy and rt_priority are the
// 41st and 40th fields of stat; the comm in parentheses may hold spaces). A thread that exits
// while it is read is left out.
inline std::multimap<std::string, TaskSched> threadsOf(pid_t pid) {
  namespace fs = std::filesystem;
  std::multimap<std::string, TaskSched> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::string comm;
    std::string stat;
    std::getline(std::ifstream(e.path() / "comm"), comm);
    std::getline(std::ifstream(e.path() / "stat"), stat);
    if (comm.empty() || stat.rfind(')') == std::string::npos) continue;
    std::istringstream rest(stat.substr(stat.rfind(')') + 2));
    std::string field;
    TaskSched s;
    for (int i = 3; rest >> field; ++i) {
      if (i == 40) s.priority = std::stoi(field);
      if (i == 41) s.policy = std::stoi(field);
    }
    out.emplace(comm, s);
  }
  return out;
}

}  // namespace drift::test
