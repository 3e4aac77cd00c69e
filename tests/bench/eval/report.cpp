#include "tests/bench/eval/report.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace drift::eval {

namespace {

std::string num(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string mrad(double rad) {
  return num(rad * 1e3, 3);
}

// DrifOv's value divided by the other strategy's (< 1: DrifOv has less of it).
std::string ratio(double drifov, double other) {
  if (other == 0.0) return drifov == 0.0 ? "1 (both 0)" : "inf";
  const double q = drifov / other;
  return q == 0.0 ? "0" : num(q, q < 0.01 ? 4 : 3);
}

std::string modeName(ReplanMode m) {
  return m == ReplanMode::kSync ? "sync" : "async";
}

const StrategyCell* findCell(const EvalResults& r, const std::string& profile,
                             policy::HandoffStrategy s) {
  for (const StrategyCell& c : r.strategy) {
    if (c.latency.name == profile && c.strategy == s) return &c;
  }
  return nullptr;
}

std::vector<const LatencyProfile*> profilesIn(const EvalResults& r) {
  std::vector<const LatencyProfile*> out;
  for (const StrategyCell& c : r.strategy) {
    bool have = false;
    for (const LatencyProfile* p : out)
      have = have || p->name == c.latency.name;
    if (!have) out.push_back(&c.latency);
  }
  return out;
}

std::string delayCell(const CellStats& s) {
  return num(s.delay.mean, 2) + " / " + num(s.delay.p95, 0) + " / " + num(s.delay.max, 0);
}

}  // namespace

std::string strategyTables(const EvalResults& r) {
  std::ostringstream o;
  for (const LatencyProfile* p : profilesIn(r)) {
    o << "#### Latency " << p->label << "\n\n"
      << "| strategy | handoffs | seam dpos mean / p95 / max (mrad) | seam dvel mean / p95 (rad/s) "
         "| seam jerk mean (rad/s^3) | jerk spike / interior median / p95 | tracking RMS / max "
         "(mrad) | underruns | late | delay mean / p95 / max (steps) | goals / episode | "
         "success | clamps |\n"
      << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (policy::HandoffStrategy s : allStrategies()) {
      const StrategyCell* c = findCell(r, p->name, s);
      if (c == nullptr) continue;
      const CellStats& x = c->stats;
      o << "| " << policy::toString(s) << " | " << x.handoffs << " | " << mrad(x.dpos.mean) << " / "
        << mrad(x.dpos.p95) << " / " << mrad(x.dpos.max) << " | " << num(x.dvel.mean) << " / "
        << num(x.dvel.p95) << " | " << num(x.seam_jerk.mean, 1) << " | " << num(x.jerk_ratio.p50, 2)
        << " / " << num(x.jerk_ratio.p95, 2) << " | " << mrad(x.tracking_rms) << " / "
        << mrad(x.tracking_max) << " | " << x.underruns << " | " << x.late << " | " << delayCell(x)
        << " | " << num(x.goals_mean, 2) << " / " << x.goals_target << " | "
        << num(x.success * 100.0, 0) << "% | " << x.safety_clamps << " |\n";
    }
    const StrategyCell* pc = findCell(r, p->name, policy::HandoffStrategy::kPrefixCopy);
    if (pc != nullptr) {
      const CellStats& x = pc->stats;
      o << "\nprefix_copy: " << x.inside_prefix << " of " << x.handoffs
        << " handoffs inside the committed prefix, " << x.inside_nonzero_pos
        << " of them with a non-zero position seam (max " << num(x.max_inside_dpos, 9) << " rad); "
        << x.slope_in_prefix << " with the next row committed too, " << x.slope_nonzero
        << " of them with a non-zero slope seam; executor's own row seam "
        << "non-zero inside the prefix: " << x.exec_inside_nonzero << "; prefix_short "
        << x.prefix_short << ", prefix_mismatch " << x.prefix_mismatch << ".\n";
    }
    o << "\n";
  }
  return o.str();
}

std::string headlineTable(const EvalResults& r) {
  std::ostringstream o;
  o << "| latency | other strategy | seam dpos mean: DrifOv / other | seam dvel mean: DrifOv / "
       "other | seam jerk mean: DrifOv / other | tracking RMS: DrifOv / other | other's dpos "
       "mean (mrad) | other's tracking RMS (mrad) |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const LatencyProfile* p : profilesIn(r)) {
    const StrategyCell* pc = findCell(r, p->name, policy::HandoffStrategy::kPrefixCopy);
    if (pc == nullptr) continue;
    const CellStats& a = pc->stats;
    for (policy::HandoffStrategy s : allStrategies()) {
      if (s == policy::HandoffStrategy::kPrefixCopy) continue;
      const StrategyCell* c = findCell(r, p->name, s);
      if (c == nullptr) continue;
      const CellStats& b = c->stats;
      o << "| " << p->label << " | " << policy::toString(s) << " | "
        << ratio(a.dpos.mean, b.dpos.mean) << " | " << ratio(a.dvel.mean, b.dvel.mean) << " | "
        << ratio(a.seam_jerk.mean, b.seam_jerk.mean) << " | "
        << ratio(a.tracking_rms, b.tracking_rms) << " | " << mrad(b.dpos.mean) << " | "
        << mrad(b.tracking_rms) << " |\n";
    }
    o << "| " << p->label << " | *(prefix_copy itself)* | dpos mean " << mrad(a.dpos.mean)
      << " mrad | dvel mean " << num(a.dvel.mean) << " rad/s | jerk mean "
      << num(a.seam_jerk.mean, 1) << " | RMS " << mrad(a.tracking_rms) << " mrad | | |\n";
  }
  return o.str();
}

std::string horizonTable(const EvalResults& r) {
  std::ostringstream o;
  o << "| safety filter | mode | n (actions per chunk) | success | goals / episode | time to goal "
       "(s) | hold "
       "time / episode (s) | hold share | handoffs | seam dpos mean / p95 (mrad) | seam dvel "
       "mean (rad/s) | tracking RMS (mrad) | underruns | late | requests / episode |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const HorizonCell& c : r.horizon) {
    const CellStats& x = c.stats;
    const double req = x.episodes > 0 ? static_cast<double>(x.requests) / x.episodes : 0.0;
    o << "| " << (c.no_accel ? "no acceleration limits" : "as configured") << " | "
      << modeName(c.mode) << " | " << c.n << " | " << num(x.success * 100.0, 0) << "% | "
      << num(x.goals_mean, 2) << " / " << x.goals_target << " | "
      << (x.time_to_goal < 0 ? std::string("-") : num(x.time_to_goal, 2)) << " | "
      << num(x.hold_s, 2) << " | " << num(x.hold_frac * 100.0, 1) << "% | " << x.handoffs << " | "
      << mrad(x.dpos.mean) << " / " << mrad(x.dpos.p95) << " | " << num(x.dvel.mean) << " | "
      << mrad(x.tracking_rms) << " | " << x.underruns << " | " << x.late << " | " << num(req, 1)
      << " |\n";
  }
  return o.str();
}

std::string headTable(const EvalResults& r) {
  std::ostringstream o;
  o << "Head: " << r.head_note << "\n\n";
  if (r.head.empty()) return o.str();
  o << "| strategy | safety filter | episodes | handoffs | inside prefix (non-zero seams) | seam "
       "dpos mean / max "
       "(mrad) | seam dvel mean (rad/s) | tracking RMS (mrad) | underruns | late | delay mean / "
       "p95 / max | goals / episode | clamps | errors |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const HeadCell& c : r.head) {
    const CellStats& x = c.stats;
    o << "| " << policy::toString(c.strategy) << " | "
      << (c.no_accel ? "no acceleration limits" : "as configured") << " | " << x.episodes << " | "
      << x.handoffs << " | " << x.inside_prefix << " (" << x.inside_nonzero_pos << ") | "
      << mrad(x.dpos.mean) << " / " << mrad(x.dpos.max) << " | " << num(x.dvel.mean) << " | "
      << mrad(x.tracking_rms) << " | " << x.underruns << " | " << x.late << " | " << delayCell(x)
      << " | " << num(x.goals_mean, 2) << " / " << x.goals_target << " | " << x.safety_clamps
      << " | " << (x.errors.empty() ? std::string("none") : x.errors.front()) << " |\n";
  }
  return o.str();
}

namespace {

std::string setupText(const EvalResults& r, const ReportContext& c) {
  const EvalOptions& o = c.options;
  std::ostringstream s;
  s << "- Command: `" << c.command << "`\n"
    << "- Robot: `" << c.config_path
    << "` (simulated robot, its executor settings), queue H = " << r.base_horizon
    << " (horizon sweep: H = " << o.sweep_horizon << ")\n"
    << "- Simulated time (no sleeping): a request begun before step k0 completes `latency` "
       "steps later; seeds "
    << o.seed << " .. " << o.seed + o.episodes - 1 << ", " << o.episodes
    << " episodes per cell (head: " << o.head_episodes << "), " << o.goals
    << " goals per episode, at most " << num(o.episode_s, 0) << " s each\n"
    << "- Scripted reference policy: gain " << c.gain << ", damping " << c.damping
    << ", observation noise " << c.noise << " rad; worker: prefix margin " << c.prefix_margin
    << ", trigger margin " << c.trigger_margin << ", delay estimator max of " << c.delay_window
    << " (initial " << c.delay_initial << ")\n"
    << "- Run time: " << num(c.wall_s, 1) << " s wall clock\n";
  return s.str();
}

EvalResults noAccelView(const EvalResults& r) {
  EvalResults v;
  v.strategy = r.strategy_no_accel;
  v.base_horizon = r.base_horizon;
  return v;
}

constexpr const char* kNoAccelNote =
    "The same strategy sweep with the joints' acceleration limits removed from the executor's "
    "safety filter (position and velocity limits kept). The filter plans the stop under its "
    "acceleration limit (it approaches a jumped target no faster than it can brake); this run "
    "shows how much of each strategy's tracking error and goal success the acceleration limit "
    "itself accounts for (see docs/evaluation.md).\n\n";

}  // namespace

std::string fullReport(const EvalResults& r, const ReportContext& ctx) {
  std::ostringstream o;
  o << "# drift_eval report\n\n"
    << setupText(r, ctx) << "\nMetric definitions: docs/evaluation.md.\n\n";
  if (!r.strategy.empty()) {
    o << "## Headline: DrifOv prefix copy against each other strategy (ratios)\n\n"
      << headlineTable(r) << "\n## Strategy x latency\n\n"
      << strategyTables(r);
  }
  if (!r.strategy_no_accel.empty()) {
    const EvalResults v = noAccelView(r);
    o << "## Safety filter without acceleration limits\n\n"
      << kNoAccelNote << "### Headline\n\n"
      << headlineTable(v) << "\n### Strategy x latency\n\n"
      << strategyTables(v);
  }
  if (!r.horizon.empty()) {
    o << "## Execution horizon: synchronous against asynchronous (prefix copy)\n\n"
      << horizonTable(r) << "\n";
  }
  o << "## DrifOv head (sim features)\n\n" << headTable(r) << "\n";
  o << "Plots: seam_position.png, seam_velocity.png, delay_hist.png, handoff_trajectories.png, "
       "horizon_sweep.png (config as given), and handoff_trajectories_no_accel.png.\n";
  return o.str();
}

std::string benchmarksSection(const EvalResults& r, const ReportContext& ctx) {
  std::ostringstream o;
  o << kBenchmarksHeading << "\n\n"
    << "`tests/bench/eval/drift_eval` runs the executor, the simulated robot and the worker's "
       "own code (WorkerCore) in simulated time with an injected inference latency (method and "
       "metrics: [docs/evaluation.md](docs/evaluation.md)). Generated by drift_eval; rerun it "
       "to refresh this section.\n\n"
    << setupText(r, ctx) << "\n";
  if (!r.strategy.empty()) {
    o << "### DrifOv prefix copy against each other strategy, same latency profile\n\n"
      << "Ratios are DrifOv's value divided by the other strategy's (0 = DrifOv had no seam at "
         "all; < 1 = DrifOv is better). Seams are measured on the executed command at every "
         "adoption against the chunk it replaced; tracking error is commanded against true "
         "joint position.\n\n"
      << headlineTable(r) << "\n";
    for (const LatencyProfile* p : profilesIn(r)) {
      const StrategyCell* pc = findCell(r, p->name, policy::HandoffStrategy::kPrefixCopy);
      if (pc == nullptr) continue;
      const CellStats& x = pc->stats;
      o << "- prefix_copy, latency " << p->label << ": " << x.underruns << " underruns, " << x.late
        << " late chunks; " << x.inside_prefix << " of " << x.handoffs
        << " handoffs inside the committed prefix, " << x.inside_nonzero_pos
        << " of those with a non-zero position seam; measured delay mean / p95 / max "
        << delayCell(x) << " steps.\n";
    }
    o << "\n";
  }
  if (!r.strategy_no_accel.empty()) {
    o << "### The same, safety filter without acceleration limits\n\n"
      << kNoAccelNote << headlineTable(noAccelView(r)) << "\n";
  }
  if (!r.horizon.empty()) {
    o << "### Execution horizon: synchronous against asynchronous\n\n" << horizonTable(r) << "\n";
  }
  o << "### DrifOv head\n\n"
    << headTable(r) << "\n"
    << "Full tables and plots: the `--out` folder (report.md, *.png).\n\n";
  return o.str();
}

std::string replaceSection(const std::string& text, const std::string& section) {
  const std::string head = kBenchmarksHeading;
  size_t at = std::string::npos;
  for (size_t p = text.find(head); p != std::string::npos; p = text.find(head, p + 1)) {
    if (p == 0 || text[p - 1] == '\n') {
      at = p;
      break;
    }
  }
  if (at == std::string::npos) {
    std::string out = text;
    if (out.empty()) out = "# Benchmarks\n\n";
    if (out.back() != '\n') out += '\n';
    if (out.size() < 2 || out[out.size() - 2] != '\n') out += '\n';
    return out + section;
  }
  size_t end = text.find("\n## ", at + head.size());
  end = end == std::string::npos ? text.size() : end + 1;
  return text.substr(0, at) + section + text.substr(end);
}

Result<void> updateBenchmarks(const std::string& path, const std::string& section) {
  std::string text;
  {
    std::ifstream in(path);
    if (in) {
      std::ostringstream ss;
      ss << in.rdbuf();
      text = ss.str();
    }
  }
  std::ofstream out(path, std::ios::trunc);
  if (!out) return errnoError("cannot write " + path);
  out << replaceSection(text, section);
  if (!out) return errnoError("cannot write " + path);
  return {};
}

}  // namespace drift::eval
