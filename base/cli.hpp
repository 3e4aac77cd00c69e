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

#include <cstdlib>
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

}  // namespace drift::base
