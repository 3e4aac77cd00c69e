// driftctl: status, statistics, e-stop/reset and plots of a running driftd (through its shm).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "base/cli.hpp"
#include "config/config.hpp"
#include "daemon/driftctl_commands.hpp"

namespace {

constexpr const char* kFooter =
    "commands:\n"
    "  status                 one screen: state, rates, lateness, delays, chunks, faults\n"
    "  watch [--interval S] [--count N]   the status screen, refreshed live\n"
    "  stats [--json]         every counter (JSON with --json)\n"
    "  estop                  latch the safe state (through the shm mailbox)\n"
    "  reset                  clear a latched fault (driftd refuses it when not in fault)\n"
    "  dump-chunk             the chunk being executed, as CSV\n"
    "  record start|stop|status [--json]   episodes of driftd's recorder (MCAP files)\n"
    "  plot [--out DIR] [--window S]  PNGs: lateness histogram, measured delays,\n"
    "                         commanded vs measured joint positions over S seconds\n"
    "segment: --shm-name /NAME, --instance NAME (= /driftd-NAME, for driftd@NAME),\n"
    "  --config FILE (its queue.shm_name and joint names), else $DRIFTCTL_SHM or /driftd\n"
    "exit codes: 0 ok, 1 error, 2 usage, 3 driftd not running, 4 no answer, 5 refused\n";

const CLI::Validator kPositive = drift::base::positiveNumber("number", "> 0");

}  // namespace

int main(int argc, char** argv) {
  using drift::daemon::CtlOptions;
  CtlOptions o;
  const char* env = std::getenv("DRIFTCTL_SHM");
  o.shm_name = env != nullptr && *env != '\0' ? env : "/driftd";
  std::string command, action, config_path, shm_flag, instance;
  double count = 0.0;

  CLI::App cli(
      "driftctl: status, statistics, e-stop/reset and plots of a running driftd "
      "(through its shm)",
      "driftctl");
  cli.footer(kFooter);
  // As before CLI11: an option given twice takes its last value.
  cli.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cli.add_option("command", command, "status | watch | stats | estop | reset | dump-chunk | plot")
      ->option_text("COMMAND");
  cli.add_option("action", action, "record: start | stop | status")->option_text("ACTION");
  auto* shm_opt =
      cli.add_option("--shm-name", shm_flag, "the segment's shm name")->option_text("/NAME");
  auto* instance_opt =
      cli.add_option("-i,--instance", instance, "the segment of driftd@NAME (= /driftd-NAME)")
          ->option_text("NAME");
  cli.add_option("--config", config_path, "the instance's config (shm name, joint names)")
      ->option_text("FILE");
  cli.add_flag("--json", o.json, "stats, record status: as JSON");
  cli.add_option("--interval", o.interval_s, "watch: refresh period")
      ->check(kPositive)
      ->option_text("S");
  cli.add_option("--count", count, "watch: refreshes, then exit")
      ->check(kPositive)
      ->option_text("N");
  cli.add_option("--timeout", o.timeout_s, "estop/reset: wait this long for driftd (default 5)")
      ->check(kPositive)
      ->option_text("S");
  cli.add_option("--window", o.window_s, "plot: seconds of history")
      ->check(kPositive)
      ->option_text("S");
  cli.add_option("--out", o.out_dir, "plot: output directory")->option_text("DIR");
  if (const auto rc = drift::base::parseCommandLine(cli, argc, argv, "driftctl", "commands"))
    return *rc;
  if (command == "help") {
    std::fputs(cli.help().c_str(), stdout);
    return 0;
  }
  if (command.empty()) {
    std::fputs(cli.help().c_str(), stderr);
    return 2;
  }
  if (cli.count("--count") != 0) o.count = static_cast<int>(count);
  // Of --shm-name and --instance, the one given last on the command line wins.
  for (const CLI::Option* opt : cli.parse_order()) {
    if (opt == instance_opt) shm_flag = "/driftd-" + instance;
    if (opt == shm_opt) shm_flag = shm_opt->as<std::string>();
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

  const bool record = command == "record";
  const bool mailbox = command == "estop" || command == "reset" || (record && action != "status");
  if (!mailbox && !record && command != "status" && command != "watch" && command != "stats" &&
      command != "dump-chunk" && command != "plot") {
    std::fprintf(stderr, "driftctl: unknown command '%s'\nrun 'driftctl --help' for the commands\n",
                 command.c_str());
    return 2;
  }
  // Observers map read-only; only the mailbox commands ask for a writable mapping.
  auto seg = drift::daemon::openSegment(o.shm_name, mailbox);
  if (!seg) {
    std::fprintf(stderr, "driftctl: %s\n", seg.error().c_str());
    return seg.error().find("No such file") != std::string::npos ? 3 : 1;
  }
  if (record) return drift::daemon::cmdRecord(*seg, action, o, stdout);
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
