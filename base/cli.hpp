#pragma once
// CLI11 for the small executables (driftd, driftctl, drift-canmotors, drift-ddspeer). It lives
// in base/ (header only; link CLI11::CLI11) so that every folder's executables can use it. GCC 12
// reports -Wnull-dereference inside libstdc++'s string code when CLI11's detail::split is
// inlined (a false positive of the middle end, not in our code); the pragma covers CLI11's
// headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

namespace drift::base {

// A CLI11 check for a number > 0 that names the value: "needs a positive number of seconds,
// got '-1'" (CLI::PositiveNumber prints its whole range instead). `what` is e.g. "number" or
// "number of seconds"; `description` is the option text's range, e.g. "SECONDS > 0".
inline CLI::Validator positiveNumber(const std::string& what, const std::string& description) {
  return CLI::Validator(
      [what](std::string& v) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0' || !(x > 0.0)) {
          return "needs a positive " + what + ", got '" + v + "'";
        }
        return {};
      },
      description);
}

// Parses argv the same way for every executable. Returns std::nullopt to go on; otherwise the
// exit status: 0 after --help (the help on stdout), 2 after a parse error ("prog: <error>" on
// stderr, then the whole help, or with `hint_topic` set only "run 'prog --help' for the
// <hint_topic>" — for driftd and driftctl, whose help is long).
inline std::optional<int> parseCommandLine(CLI::App& cli, int argc, char** argv, const char* prog,
                                           const char* hint_topic = nullptr) {
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(cli.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    if (hint_topic != nullptr) {
      std::fprintf(stderr, "%s: %s\nrun '%s --help' for the %s\n", prog, e.what(), prog,
                   hint_topic);
    } else {
      std::fprintf(stderr, "%s: %s\n%s", prog, e.what(), cli.help().c_str());
    }
    return 2;
  }
  return std::nullopt;
}

}  // namespace drift::base
