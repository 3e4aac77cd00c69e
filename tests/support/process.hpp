#pragma once
// Starting driftd (or any binary) as a real child process in tests, with its output in a file.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace drift::test {

class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& log_path) : log_(log_path) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> args;
    for (const auto& a : argv)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  // True until the child exited (it is not reaped here; wait() still returns its status).
  bool running() const {
    siginfo_t si{};
    return pid_ > 0 && !reaped_ &&
           waitid(P_PID, static_cast<id_t>(pid_), &si, WEXITED | WNOHANG | WNOWAIT) == 0 &&
           si.si_pid == 0;
  }
  // Never kill(-1, ...) or kill(0, ...): that would signal every process of the user / group.
  void signal(int sig) const {
    if (pid_ > 0) kill(pid_, sig);
  }
  // Exit code, or 128 + signal; -1 if it did not end within timeout_s.
  int wait(double timeout_s) {
    if (pid_ <= 0) return -2;  // never started
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        reaped_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }
  std::string output() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  std::string log_;
};

// Number after "key": in a flat JSON text (first occurrence); NAN if absent.
inline double jsonNumber(const std::string& json, const std::string& key) {
  const auto p = json.find("\"" + key + "\":");
  if (p == std::string::npos) return std::nan("");
  return std::stod(json.substr(p + key.size() + 3));
}

// `driftctl stats --json --shm-name shm` run as another process: its stdout ("" on failure).
inline std::string driftctlStats(const std::string& bin_dir, const std::string& shm) {
  const std::string cmd =
      bin_dir + "/daemon/driftctl stats --json --shm-name " + shm + " 2>/dev/null";
  std::FILE* f = popen(cmd.c_str(), "r");
  if (f == nullptr) return {};
  std::string out;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0)
    out.append(buf, n);
  pclose(f);
  return out;
}

// A HAL counter of a telemetry JSON ("hal_counters": {"counters": {"name": N}}); -1 if absent.
inline long halCounter(const std::string& json, const std::string& name) {
  const auto p = json.find("\"" + name + "\":");
  if (p == std::string::npos) return -1;
  return std::stol(json.substr(p + name.size() + 3));
}

// Runs driftctlStats until `pred` holds on its output or `alive()` turns false (at most ~50 s);
// returns the last non-empty output.
template <class Pred, class Alive>
std::string pollDriftctlStats(const std::string& bin_dir, const std::string& shm, Pred pred,
                              Alive alive) {
  std::string last;
  for (int i = 0; i < 1000; ++i) {
    const std::string s = driftctlStats(bin_dir, shm);
    if (!s.empty()) last = s;
    if (!s.empty() && pred(s)) return s;
    if (!alive()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return last;
}

inline std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace drift::test
