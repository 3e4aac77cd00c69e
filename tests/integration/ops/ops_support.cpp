#include "tests/integration/ops/ops_support.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "base/clock.hpp"
#include "rt/shm_segment.hpp"
#include "rt/telemetry.hpp"

namespace drift::ops_test {

namespace fs = std::filesystem;

namespace {

std::string envOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

double nowS() {
  return static_cast<double>(base::monotonicNs()) / 1e9;
}

std::atomic<int> g_counter{0};

}  // namespace

// The environment wins (CTest sets it); the configure-time paths cover a test binary started
// by hand and a CTest ENVIRONMENT property that lost an entry.
std::string binaryDir() {
  return envOr("DRIFT_BINARY_DIR", DRIFT_OPS_BINARY_DIR);
}
std::string sourceDir() {
  return envOr("DRIFT_SOURCE_DIR", DRIFT_OPS_SOURCE_DIR);
}
std::string driftdPath() {
  return binaryDir() + "/daemon/driftd";
}
std::string driftctlPath() {
  return binaryDir() + "/daemon/driftctl";
}

TempDir::TempDir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("drift-ops-" + tag + "-XXXXXX")).string();
  if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed: " + tmpl);
  path_ = tmpl;
  // Other users (the unprivileged driftctl of the permission test) must reach files in here.
  fs::permissions(path_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                             fs::perms::others_read | fs::perms::others_exec);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string uniqueShmName(const std::string& tag) {
  return "/drift-ops-" + tag + "-" + std::to_string(::getpid()) + "-" +
         std::to_string(g_counter.fetch_add(1));
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool fileExists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

void writeSimConfig(const std::string& path,
                    const std::vector<std::pair<std::string, std::string>>& replace) {
  std::string text = readFile(sourceDir() + "/config/sim-trajectory.yaml");
  auto sub = [&](const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    if (at == std::string::npos) throw std::runtime_error("sim-trajectory.yaml has no '" + from + "'");
    text.replace(at, from.size(), to);
  };
  sub("file: trajectories/sim_reach.csv",
      "file: " + sourceDir() + "/config/trajectories/sim_reach.csv");
  for (const auto& [from, to] : replace)
    sub(from, to);
  std::ofstream(path) << text;
}

Spawned spawn(const std::vector<std::string>& argv, const std::string& out_path,
              const std::string& err_path, const std::map<std::string, std::string>& env) {
  Spawned s;
  s.out_path = out_path;
  s.err_path = err_path;
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out < 0 || err < 0) ::_exit(126);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(err, STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    // The test runner may have signals blocked (gtest threads); give the child a clean mask.
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    for (const auto& [k, v] : env)
      ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> args;
    for (const auto& a : argv)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  s.pid = pid;
  return s;
}

std::optional<int> waitExit(pid_t pid, double timeout_s) {
  const double until = nowS() + timeout_s;
  while (true) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) {
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
      return -1;
    }
    if (r < 0) return -1;
    if (nowS() > until) return std::nullopt;
    ::usleep(10'000);
  }
}

void killHard(pid_t pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
}

RunResult run(const std::vector<std::string>& argv, double timeout_s,
              const std::map<std::string, std::string>& env) {
  TempDir d("run");
  const Spawned s = spawn(argv, d.file("out"), d.file("err"), env);
  RunResult r;
  const auto code = waitExit(s.pid, timeout_s);
  if (!code) {
    killHard(s.pid);
    r.code = -1;
  } else {
    r.code = *code;
  }
  r.out = readFile(d.file("out"));
  r.err = readFile(d.file("err"));
  return r;
}

bool waitFor(const std::function<bool()>& pred, double timeout_s) {
  const double until = nowS() + timeout_s;
  while (!pred()) {
    if (nowS() > until) return false;
    ::usleep(10'000);
  }
  return true;
}

std::optional<double> jsonNumber(const std::string& json, const std::string& key,
                                 const std::string& after) {
  size_t from = 0;
  if (!after.empty()) {
    from = json.find(after);
    if (from == std::string::npos) return std::nullopt;
  }
  const std::string k = "\"" + key + "\":";
  const size_t at = json.find(k, from);
  if (at == std::string::npos) return std::nullopt;
  const char* p = json.c_str() + at + k.size();
  char* end = nullptr;
  const double v = std::strtod(p, &end);
  if (end == p) return std::nullopt;
  return v;
}

std::optional<std::string> jsonString(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\":\"";
  const size_t at = json.find(k);
  if (at == std::string::npos) return std::nullopt;
  const size_t end = json.find('"', at + k.size());
  if (end == std::string::npos) return std::nullopt;
  return json.substr(at + k.size(), end - at - k.size());
}

Daemon::Daemon(const std::string& tag, std::vector<std::pair<std::string, std::string>> replace,
               std::vector<std::string> extra_args, std::map<std::string, std::string> env)
    : dir_(tag), shm_(uniqueShmName(tag)), config_(dir_.file("driftd.yaml")) {
  writeSimConfig(config_, replace);
  std::vector<std::string> argv = {driftdPath(),    "--config", config_,       "--shm-name", shm_,
                                   "--report-json", report(),   "--no-status", "--duration", "300"};
  for (auto& a : extra_args)
    argv.push_back(std::move(a));
  proc_ = spawn(argv, dir_.file("stdout.log"), dir_.file("stderr.log"), env);
}

Daemon::~Daemon() {
  if (!reaped_) killHard(proc_.pid);
  ::shm_unlink(shm_.c_str());  // a killed driftd leaves its segment behind
}

bool Daemon::waitMoving(double timeout_s) const {
  return waitFor(
      [&] {
        auto seg = rt::ShmSegment::open(shm_, false);
        if (!seg) return false;
        const rt::TelemetrySnapshot s = rt::snapshotTelemetry(*seg);
        return s.adopted >= 1 && s.current_seq != 0 && s.lifecycle == rt::Lifecycle::kActive;
      },
      timeout_s);
}

bool Daemon::waitLog(const std::string& needle, double timeout_s) const {
  return waitFor([&] { return log().find(needle) != std::string::npos; }, timeout_s);
}

std::optional<int> Daemon::stop(int sig, double timeout_s) {
  ::kill(proc_.pid, sig);
  auto code = waitExit(proc_.pid, timeout_s);
  if (code) reaped_ = true;
  return code;
}

RunResult Daemon::ctl(const std::vector<std::string>& args, double timeout_s) const {
  std::vector<std::string> argv = {driftctlPath(), "--shm-name", shm_};
  argv.insert(argv.end(), args.begin(), args.end());
  return run(argv, timeout_s);
}

}  // namespace drift::ops_test
