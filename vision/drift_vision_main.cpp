// drift-vision: the vision process beside driftd (docs/vision.md). Cameras, the built-in
// encoder and the DDS bridge run here, not in the RT daemon: driftd links no camera or video
// library, and a camera driver crash cannot take the motors down.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "vision/pipeline/vision_app.hpp"

namespace {

void usage(FILE* f) {
  std::fprintf(f,
               "usage: drift-vision --config FILE [--shm-name /NAME] [--duration SECONDS]\n"
               "                    [--report-json FILE]\n"
               "  --config FILE       driftd's configuration (cameras:, policy.features)\n"
               "  --shm-name /NAME    override queue.shm_name (as driftd's --shm-name)\n"
               "  --duration SECONDS  run this long, then stop (default: until SIGTERM)\n"
               "  --report-json FILE  write the cameras' and the backbone's counters as JSON\n");
}

double seconds(const std::string& v, const char* name) {
  char* end = nullptr;
  const double s = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(s > 0.0)) {
    std::fprintf(stderr, "drift-vision: %s needs a positive number of seconds, got '%s'\n", name,
                 v.c_str());
    std::exit(2);
  }
  return s;
}

}  // namespace

extern "C" void onShutdownSignal(int sig) {
  drift::vision::noteShutdownSignal(sig);
}

int main(int argc, char** argv) {
  // Threads started from here on inherit the mask, and the main loop takes the signals
  // synchronously. A library may have started threads at load time, before main() (OpenBLAS's
  // pool, pulled in by OpenCV): a signal the kernel hands to one of those runs this handler
  // instead of the default action, which would end the process without stopping cleanly.
  struct sigaction sa {};
  sa.sa_handler = onShutdownSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  drift::vision::VisionOptions opts;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "drift-vision: %s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--config") {
      opts.config_path = value("--config");
    } else if (a == "--shm-name") {
      opts.shm_name = value("--shm-name");
    } else if (a == "--duration") {
      opts.duration_s = seconds(value("--duration"), "--duration");
    } else if (a == "--report-json") {
      opts.report_json = value("--report-json");
    } else if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "drift-vision: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (opts.config_path.empty()) {
    usage(stderr);
    return 2;
  }
  drift::vision::VisionApp app(opts);
  bool nothing_to_do = false;
  if (auto r = app.configure(nothing_to_do); !r) {
    std::fprintf(stderr, "drift-vision: error: %s\n", r.error().c_str());
    return 1;
  }
  if (nothing_to_do) {
    // Not a failure: the unit may be enabled on a robot whose config has no camera path.
    std::fprintf(stderr,
                 "drift-vision: policy.features.source is 'sim' (or absent): no cameras in the "
                 "vision path, nothing to do\n");
    return 0;
  }
  return app.run();
}
