#pragma once
// Helpers of the operations tests: real driftd/driftctl processes, per-test configs and shm
// names, output capture, and polling with generous timeouts (the CI VM is small and noisy; the
// tests wait for values, they never assert on durations).

#include <signal.h>
#include <sys/types.h>

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace drift::ops_test {

std::string binaryDir();  // $DRIFT_BINARY_DIR
std::string sourceDir();  // $DRIFT_SOURCE_DIR
std::string driftdPath();
std::string driftctlPath();

// A fresh temporary directory, removed (recursively) on destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Unique per process and call: tests may run in parallel.
std::string uniqueShmName(const std::string& tag);

// config/sim-trajectory.yaml with the trajectory path made absolute and `replace` applied (each key is a
// literal substring of sim-trajectory.yaml replaced by its value). Written to `path`.
void writeSimConfig(const std::string& path,
                    const std::vector<std::pair<std::string, std::string>>& replace = {});

std::string readFile(const std::string& path);
bool fileExists(const std::string& path);

struct Spawned {
  pid_t pid = -1;
  std::string out_path, err_path;
};

// fork/exec `argv` with `env` added to the environment; stdout/stderr go to files.
Spawned spawn(const std::vector<std::string>& argv, const std::string& out_path,
              const std::string& err_path, const std::map<std::string, std::string>& env = {});

// Waits for the child; nullopt if it did not exit within timeout_s (it is then left running).
// Otherwise the exit status (WEXITSTATUS, or 128 + signal).
std::optional<int> waitExit(pid_t pid, double timeout_s);
// SIGKILL + reap, for cleanup paths.
void killHard(pid_t pid);

struct RunResult {
  int code = -1;
  std::string out, err;
};
// Runs a command to completion (timeout_s, then SIGKILL and code -1).
RunResult run(const std::vector<std::string>& argv, double timeout_s = 120.0,
              const std::map<std::string, std::string>& env = {});

// Polls `pred` every 10 ms until it is true or timeout_s passes.
bool waitFor(const std::function<bool()>& pred, double timeout_s);

// A number in flat JSON text: the first `"key":<number>` after `after` (if given).
std::optional<double> jsonNumber(const std::string& json, const std::string& key,
                                 const std::string& after = "");
// The first `"key":"<string>"`.
std::optional<std::string> jsonString(const std::string& json, const std::string& key);

// A driftd on the simulated robot with its own shm name, config and output files; stopped
// (SIGKILL if still running) on destruction.
class Daemon {
 public:
  Daemon(const std::string& tag, std::vector<std::pair<std::string, std::string>> replace = {},
         std::vector<std::string> extra_args = {}, std::map<std::string, std::string> env = {});
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Waits until the segment exists and the executor has adopted at least one chunk.
  bool waitMoving(double timeout_s = 60.0) const;
  bool waitLog(const std::string& needle, double timeout_s = 60.0) const;
  std::string log() const { return readFile(proc_.err_path); }
  std::optional<int> stop(int sig = SIGTERM, double timeout_s = 60.0);

  pid_t pid() const { return proc_.pid; }
  const std::string& shm() const { return shm_; }
  const std::string& config() const { return config_; }
  std::string report() const { return dir_.file("report.json"); }
  const TempDir& dir() const { return dir_; }
  // driftctl against this daemon's segment.
  RunResult ctl(const std::vector<std::string>& args, double timeout_s = 60.0) const;

 private:
  TempDir dir_;
  std::string shm_;
  std::string config_;
  Spawned proc_;
  bool reaped_ = false;
};

}  // namespace drift::ops_test
