// driftd: real-time control daemon for one-step drifting robot policies.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "base/cli.hpp"
#include "daemon/app.hpp"
#include "daemon/config_check.hpp"
#include "daemon/signal_guard.hpp"
#include "record/replay.hpp"

namespace {

// Blocks SIGINT/SIGTERM/SIGHUP before main() and before any thread of driftd's own code, and
// installs the forwarding handler (signal_guard.hpp). Priority 101 is the earliest a program
// may ask for, but it only orders the constructors of this executable: the dynamic loader runs
// the constructors of every shared library first (libblas.so.3's OpenBLAS, linked through
// OpenCV until the cameras moved to drift-vision, started its thread pool there), and such
// threads inherit the mask of that moment, with nothing blocked. Hence the check of every
// thread's mask in main(), and the forwarder as a second layer.
__attribute__((constructor(101))) void guardSignalsBeforeMain() {
  drift::daemon::blockSupervisorSignals();
  (void)drift::daemon::installSignalForwarder();  // an error is reported again from main()
}

// --check-config: the start-up checks without starting anything.
int checkConfig(const std::string& path, const std::string& shm_name, double sim_speed) {
  // The same checks as start-up (App::configure), in the same order, with the same messages.
  auto cfg = drift::daemon::validateAll(path, {shm_name, sim_speed});
  if (!cfg) {
    std::fprintf(stderr, "driftd: error: %s\n", cfg.error().c_str());
    return 1;
  }
  std::printf("driftd: %s is valid\n", cfg->file.c_str());
  return 0;
}

// Every thread must block the supervisor signals (the main thread does since the
// constructor). No library of driftd's starts a thread before main() (driftd links neither
// OpenCV nor libblas.so.3 any more), so a thread that leaves one unblocked is a new dependency
// starting threads behind our back: refuse to start and name it. The forwarder stays, as a
// second layer, for the window between such a thread's start and this check.
int checkSignalSetup() {
  if (auto r = drift::daemon::installSignalForwarder(); !r) {
    std::fprintf(stderr, "driftd: error: %s\n", r.error().c_str());
    return 1;
  }
  auto threads = drift::daemon::checkSignalMasks();
  if (!threads) {
    std::fprintf(stderr, "driftd: error: %s\n", threads.error().c_str());
    return 1;
  }
  if (!threads->empty()) {
    std::fprintf(stderr,
                 "driftd: error: thread(s) started before main() leave supervisor signals "
                 "unblocked (%s): a linked or preloaded library starts threads before main(); "
                 "refusing to start\n",
                 drift::daemon::describe(threads.value()).c_str());
    return 1;
  }
  return 0;
}

// --replay: the recorded episode through the real executor, no HAL, no clock (record/replay.hpp).
// Exit 0 when the replay is bit-identical to the recording (with another --config: when it
// ran), 4 when commands differ under the recorded config, 1 on an error.
int replay(const drift::record::ReplayOptions& o) {
  auto s = drift::record::runReplay(o);
  if (!s) {
    std::fprintf(stderr, "driftd: error: %s\n", s.error().c_str());
    return 1;
  }
  std::printf("%s\n", drift::record::toJson(s.value()).c_str());
  if (!o.config_path.empty()) return 0;
  if (!s->bitIdentical()) {
    std::fprintf(stderr,
                 "driftd: replay: %llu of %llu ticks differ from the recording (first at tick "
                 "%lld)\n",
                 static_cast<unsigned long long>(s->differing_ticks),
                 static_cast<unsigned long long>(s->ticks),
                 static_cast<long long>(s->first_difference_tick));
    return 4;
  }
  return 0;
}

const CLI::Validator kPositiveSeconds =
    drift::base::positiveNumber("number of seconds", "SECONDS > 0");

}  // namespace

int main(int argc, char** argv) {
  drift::daemon::AppOptions opts;
  opts.status_line = isatty(STDERR_FILENO) != 0;
  bool check_only = false;

  CLI::App cli("driftd: real-time control daemon for one-step drifting robot policies", "driftd");
  // As before CLI11: an option given twice takes its last value.
  cli.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  drift::record::ReplayOptions replay_opts;
  cli.add_option("--config", opts.config_path,
                 "instance configuration (YAML), e.g. config/sim.yaml; with --replay: the "
                 "config to replay under instead of the recorded one")
      ->option_text("FILE");
  cli.add_option("--replay", replay_opts.file,
                 "replay a recording (MCAP) through the executor and compare its commands")
      ->option_text("FILE.mcap");
  cli.add_option("--replay-out", replay_opts.out_csv,
                 "with --replay: per tick, the replayed and recorded positions (CSV)")
      ->option_text("FILE.csv");
  cli.add_option("--duration", opts.duration_s,
                 "run this long, then stop safely (default: until SIGTERM)")
      ->check(kPositiveSeconds)
      ->option_text("SECONDS");
  cli.add_option("--report-json", opts.report_json, "write the final telemetry as JSON")
      ->option_text("FILE");
  std::string sim_speed;
  cli.add_option("--sim-speed", sim_speed,
                 "simulated seconds per wall second for hal.type sim and mujoco (default 1); "
                 "'max': no deadlines, as fast as the machine goes (overruns not counted)")
      ->check(CLI::Range(0.01, 100.0) | CLI::IsMember({"max"}))
      ->option_text("FACTOR|max");
  cli.add_option("--sim-duration", opts.sim_duration_s,
                 "hal.type sim and mujoco: stop safely after this many simulated seconds")
      ->check(kPositiveSeconds)
      ->option_text("SECONDS");
  cli.add_option("--stop-on-success", opts.stop_on_success_s,
                 "hal.type mujoco: stop safely once the task's success detector has held for "
                 "this many simulated seconds")
      ->check(kPositiveSeconds)
      ->option_text("SECONDS");
  cli.add_option("--shm-name", opts.shm_name, "override queue.shm_name")->option_text("/NAME");
  // The last of --status / --no-status wins.
  cli.add_flag_callback(
      "--status", [&] { opts.status_line = true; },
      "one-line status each second (default on a terminal)");
  cli.add_flag_callback(
      "--no-status", [&] { opts.status_line = false; }, "no status line");
  cli.add_flag("--check-config", check_only, "validate the configuration and exit");
  // TEST ONLY, deliberately hidden (empty group): freezes the executor loop after SECONDS so
  // that tests can prove the systemd watchdog pings stop (docs/operations.md).
  cli.add_option("--test-hang-executor-after", opts.test_hang_after_s)
      ->check(kPositiveSeconds)
      ->group("");
  if (const auto rc = drift::base::parseCommandLine(cli, argc, argv, "driftd", "options"))
    return *rc;

  if (sim_speed == "max") {
    opts.sim_speed = std::numeric_limits<double>::infinity();
  } else if (!sim_speed.empty()) {
    opts.sim_speed = std::stod(sim_speed);  // CLI::Range checked it
  }
  if (!replay_opts.file.empty()) {
    replay_opts.config_path = opts.config_path;
    return replay(replay_opts);
  }
  if (opts.config_path.empty()) {
    std::fprintf(stderr, "driftd: --config is required\nrun 'driftd --help' for the options\n");
    return 2;
  }
  if (check_only) return checkConfig(opts.config_path, opts.shm_name, opts.sim_speed);
  if (int rc = checkSignalSetup(); rc != 0) return rc;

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
