#pragma once
// Child processes (driftd, drift-ddspeer) for the DDS integration tests, and the small readers
// of their JSON reports and counter lines.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/process.hpp"  // jsonNumber, driftctlStats, halCounter

namespace drift::test {

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Spawns argv with stdout and stderr redirected to `log`. `before_exec`, when given, runs in the
// child just before exec (e.g. to drop a privilege); a non-zero return ends the child with that
// exit status instead.
inline pid_t spawn(const std::vector<std::string>& argv, const std::filesystem::path& log,
                   int (*before_exec)() = nullptr) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    if (before_exec != nullptr) {
      if (const int rc = before_exec(); rc != 0) _exit(rc);
    }
    std::vector<char*> a;
    for (const auto& s : argv)
      a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

// Waits for a child with a generous limit; kills it (and fails) past the limit.
inline int waitChild(pid_t pid, double limit_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  ADD_FAILURE() << "child " << pid << " did not exit within " << limit_s << " s";
  return -1;
}

inline std::string jsonString(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\":\\s*\"([^\"]*)\"");
  std::smatch m;
  return std::regex_search(json, m, re) ? std::string(m[1]) : std::string();
}

inline std::vector<double> jsonArray(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\":\\s*\\[([^\\]]*)\\]");
  std::smatch m;
  std::vector<double> out;
  if (!std::regex_search(json, m, re)) return out;
  std::stringstream ss(m[1]);
  std::string item;
  while (std::getline(ss, item, ','))
    out.push_back(std::stod(item));
  return out;
}

inline long counter(const std::string& log, const std::string& key) {
  const std::regex re(" " + key + "=(-?[0-9]+)");
  std::smatch m;
  return std::regex_search(log, m, re) ? std::stol(m[1]) : -1;
}

}  // namespace drift::test
