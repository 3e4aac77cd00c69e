// driftctl: status, statistics, e-stop/reset and plots of a running driftd (through its shm).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "config/config.hpp"
#include "daemon/driftctl_commands.hpp"

namespace {

void usage(FILE* f) {
  std::fprintf(
      f,
      "usage: driftctl [--shm-name /NAME | --instance NAME | --config FILE] COMMAND [OPTIONS]\n"
      "commands:\n"
      "  status                 one screen: state, rates, lateness, delays, chunks, faults\n"
      "  watch [--interval S] [--count N]   the status screen, refreshed live\n"
      "  stats [--json]         every counter (JSON with --json)\n"
      "  estop                  latch the safe state (through the shm mailbox)\n"
      "  reset                  clear a latched fault (driftd refuses it when not in fault)\n"
      "  dump-chunk             the chunk being executed, as CSV\n"
      "  plot [--out DIR] [--window S]  PNGs: lateness histogram, measured delays,\n"
      "                         commanded vs measured joint positions over S seconds\n"
      "segment: --shm-name /NAME, --instance NAME (= /driftd-NAME, for driftd@NAME),\n"
      "  --config FILE (its queue.shm_name and joint names), else $DRIFTCTL_SHM or /driftd\n"
      "  --timeout S            estop/reset: wait this long for driftd (default 5)\n"
      "exit codes: 0 ok, 1 error, 2 usage, 3 driftd not running, 4 no answer, 5 refused\n");
}

bool parseSeconds(const std::string& v, double& out) {
  char* end = nullptr;
  out = std::strtod(v.c_str(), &end);
  return end != v.c_str() && *end == '\0' && out > 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  using drift::daemon::CtlOptions;
  CtlOptions o;
  const char* env = std::getenv("DRIFTCTL_SHM");
  o.shm_name = env != nullptr && *env != '\0' ? env : "/driftd";
  std::string command, config_path, shm_flag;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "driftctl: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto seconds = [&](double& out) {
      const std::string v = value();
      if (!parseSeconds(v, out)) {
        std::fprintf(stderr, "driftctl: %s needs a positive number, got '%s'\n", a.c_str(),
                     v.c_str());
        std::exit(2);
      }
    };
    if (a == "--shm-name") {
      shm_flag = value();
    } else if (a == "--instance" || a == "-i") {
      shm_flag = "/driftd-" + value();
    } else if (a == "--config") {
      config_path = value();
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--interval") {
      seconds(o.interval_s);
    } else if (a == "--count") {
      double c = 0;
      seconds(c);
      o.count = static_cast<int>(c);
    } else if (a == "--timeout") {
      seconds(o.timeout_s);
    } else if (a == "--window") {
      seconds(o.window_s);
    } else if (a == "--out") {
      o.out_dir = value();
    } else if (a == "--help" || a == "-h" || a == "help") {
      usage(stdout);
      return 0;
    } else if (!a.empty() && a[0] != '-' && command.empty()) {
      command = a;
    } else {
      std::fprintf(stderr, "driftctl: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (command.empty()) {
    usage(stderr);
    return 2;
  }
  if (!config_path.empty()) {
    auto cfg = drift::config::loadConfig(config_path);
    if (!cfg) {
      std::fprintf(stderr, "driftctl: %s\n", cfg.error().c_str());
      return 1;
    }
    o.shm_name = cfg->queue.shm_name;
    for (const auto& j : cfg->robot.joints)
      o.joint_names.push_back(j.name);
  }
  if (!shm_flag.empty()) o.shm_name = shm_flag;

  const bool mailbox = command == "estop" || command == "reset";
  if (!mailbox && command != "status" && command != "watch" && command != "stats" &&
      command != "dump-chunk" && command != "plot") {
    std::fprintf(stderr, "driftctl: unknown command '%s'\n", command.c_str());
    usage(stderr);
    return 2;
  }
  // Observers map read-only; only the mailbox commands ask for a writable mapping.
  auto seg = drift::daemon::openSegment(o.shm_name, mailbox);
  if (!seg) {
    std::fprintf(stderr, "driftctl: %s\n", seg.error().c_str());
    return seg.error().find("No such file") != std::string::npos ? 3 : 1;
  }
  if (command == "status") return drift::daemon::cmdStatus(*seg, o, stdout);
  if (command == "watch") return drift::daemon::cmdWatch(*seg, o);
  if (command == "stats") return drift::daemon::cmdStats(*seg, o, stdout);
  if (command == "dump-chunk") return drift::daemon::cmdDumpChunk(*seg, o, stdout);
  if (command == "plot") return drift::daemon::cmdPlot(*seg, o);
  return drift::daemon::cmdMailbox(
      *seg,
      command == "estop" ? drift::rt::MailboxCommand::kEstop : drift::rt::MailboxCommand::kReset,
      o);
}
