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
