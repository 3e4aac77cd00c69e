// driftd: real-time control daemon for one-step drifting robot policies.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "daemon/app.hpp"
#include "daemon/config_check.hpp"

namespace {

void usage(FILE* f) {
  std::fprintf(f,
               "usage: driftd --config FILE [--duration SECONDS] [--report-json FILE]\n"
               "              [--shm-name /NAME] [--status | --no-status] [--check-config]\n"
               "  --config FILE       instance configuration (YAML), e.g. config/sim.yaml\n"
               "  --duration SECONDS  run this long, then stop safely (default: until SIGTERM)\n"
               "  --report-json FILE  write the final telemetry as JSON\n"
               "  --shm-name /NAME    override queue.shm_name\n"
               "  --status            one-line status each second (default on a terminal)\n"
               "  --check-config      validate the configuration and exit\n");
}

}  // namespace

int main(int argc, char** argv) {
  drift::daemon::AppOptions opts;
  opts.status_line = isatty(STDERR_FILENO) != 0;
  bool check_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "driftd: %s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--config") {
      opts.config_path = value("--config");
    } else if (a == "--duration") {
      const std::string v = value("--duration");
      char* end = nullptr;
      opts.duration_s = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(opts.duration_s > 0.0)) {
        std::fprintf(stderr, "driftd: --duration needs a positive number of seconds, got '%s'\n",
                     v.c_str());
        return 2;
      }
    } else if (a == "--report-json") {
      opts.report_json = value("--report-json");
    } else if (a == "--shm-name") {
      opts.shm_name = value("--shm-name");
    } else if (a == "--status") {
      opts.status_line = true;
    } else if (a == "--no-status") {
      opts.status_line = false;
    } else if (a == "--test-hang-executor-after") {
      // TEST ONLY, deliberately not in usage(): freezes the executor loop after SECONDS so
      // that tests can prove the systemd watchdog pings stop (docs/operations.md).
      const std::string v = value("--test-hang-executor-after");
      char* end = nullptr;
      opts.test_hang_after_s = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(opts.test_hang_after_s > 0.0)) {
        std::fprintf(stderr, "driftd: --test-hang-executor-after needs seconds > 0, got '%s'\n",
                     v.c_str());
        return 2;
      }
    } else if (a == "--check-config") {
      check_only = true;
    } else if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "driftd: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (opts.config_path.empty()) {
    usage(stderr);
    return 2;
  }
  if (check_only) {
    // The same checks as start-up (App::configure), in the same order, with the same messages.
    auto cfg = drift::daemon::validateAll(opts.config_path, {opts.shm_name});
    if (!cfg) {
      std::fprintf(stderr, "driftd: error: %s\n", cfg.error().c_str());
      return 1;
    }
    std::printf("driftd: %s is valid\n", cfg->file.c_str());
    return 0;
  }
  // Block the shutdown signals in every thread; the supervisor waits for them synchronously.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  drift::daemon::App app(opts);
  if (auto r = app.configure(); !r) {
    std::fprintf(stderr, "driftd: error: %s\n", r.error().c_str());
    return 1;
  }
  if (auto r = app.activate(); !r) {
    std::fprintf(stderr, "driftd: error: %s\n", r.error().c_str());
    return 1;
  }
  return app.run();
}
