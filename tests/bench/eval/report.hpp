#pragma once
// Markdown of the evaluation: one table per sweep (results/eval/report.md) and the headline
// section of BENCHMARKS.md (DrifOv prefix copy against every other strategy, as ratios).

#include <string>

#include "base/result.hpp"
#include "tests/bench/eval/sweeps.hpp"

namespace drift::eval {

struct ReportContext {
  std::string command;      // the exact command line
  std::string config_path;  // robot config used
  EvalOptions options;
  double gain = 0.0, damping = 0.0, noise = 0.0;  // scripted reference policy
  uint32_t prefix_margin = 0, trigger_margin = 0, delay_window = 0, delay_initial = 0;
  double wall_s = 0.0;  // how long the whole run took (real time)
};

std::string strategyTables(const EvalResults& r);
std::string headlineTable(const EvalResults& r);
std::string horizonTable(const EvalResults& r);
std::string headTable(const EvalResults& r);
std::string fullReport(const EvalResults& r, const ReportContext& ctx);

// The section "## Asynchronous inference evaluation (issue 4)" of BENCHMARKS.md.
inline constexpr const char* kBenchmarksHeading = "## Asynchronous inference evaluation (issue 4)";
std::string benchmarksSection(const EvalResults& r, const ReportContext& ctx);
// Replaces that section in `text` (up to the next "## " heading) or appends it; every other
// section is kept as it is.
std::string replaceSection(const std::string& text, const std::string& section);
Result<void> updateBenchmarks(const std::string& path, const std::string& section);

}  // namespace drift::eval
