#include "tests/bench/eval/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace drift::eval {

namespace {

const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kGray(150, 150, 150);
// BGR: blue, orange, green, red, purple.
const std::vector<cv::Scalar> kPalette = {cv::Scalar(180, 119, 31), cv::Scalar(14, 127, 255),
                                          cv::Scalar(44, 160, 44), cv::Scalar(40, 39, 214),
                                          cv::Scalar(189, 103, 148)};

std::string fmt(double v) {
  char b[32];
  const double a = std::abs(v);
  if (v == std::round(v) && a < 1e5) {
    std::snprintf(b, sizeof b, "%.0f", v);
  } else if (a < 0.01 || a >= 1e5) {
    std::snprintf(b, sizeof b, "%.1e", v);
  } else {
    std::snprintf(b, sizeof b, "%.*f", a < 1.0 ? 2 : (a < 10.0 ? 1 : 0), v);
  }
  return b;
}

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.42,
          const cv::Scalar& c = kBlack, int thick = 1) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, thick, cv::LINE_AA);
}

int textWidth(const std::string& s, double scale = 0.42) {
  int base = 0;
  return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width;
}

double niceStep(double range, int n) {
  const double raw = range / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) return m * mag;
  }
  return 10.0 * mag;
}

// A data rectangle inside the image with linear (or log-x) mapping.
class Axes {
 public:
  Axes(cv::Mat& img, cv::Rect area, double x0, double x1, double y0, double y1, bool logx = false)
      : img_(img), r_(area), x0_(x0), x1_(x1), y0_(y0), y1_(y1), logx_(logx) {
    if (y1_ <= y0_) y1_ = y0_ + 1.0;
    if (x1_ <= x0_) x1_ = x0_ + 1.0;
  }
  cv::Point map(double x, double y) const {
    const double fx = logx_ ? (std::log(x) - std::log(x0_)) / (std::log(x1_) - std::log(x0_))
                            : (x - x0_) / (x1_ - x0_);
    const double fy = (y - y0_) / (y1_ - y0_);
    return {r_.x + static_cast<int>(std::lround(fx * r_.width)),
            r_.y + r_.height - static_cast<int>(std::lround(fy * r_.height))};
  }
  void frame(const std::string& title, const std::string& xlabel, const std::string& ylabel,
             const std::vector<double>& xticks = {}, bool numeric_x = true) {
    const double ys = niceStep(y1_ - y0_, 5);
    for (double y = std::ceil(y0_ / ys) * ys; y <= y1_ + 1e-12; y += ys) {
      const cv::Point a = map(x0_, y);
      cv::line(img_, a, {r_.x + r_.width, a.y}, kGrid, 1);
      const std::string s = fmt(y);
      text(img_, s, {r_.x - 6 - textWidth(s, 0.38), a.y + 4}, 0.38);
    }
    std::vector<double> xt = xticks;
    if (xt.empty() && numeric_x) {
      const double xs = niceStep(x1_ - x0_, 6);
      for (double x = std::ceil(x0_ / xs) * xs; x <= x1_ + 1e-12; x += xs)
        xt.push_back(x);
    }
    for (double x : xt) {
      const cv::Point a = map(x, y0_);
      cv::line(img_, a, {a.x, a.y + 4}, kBlack, 1);
      const std::string s = fmt(x);
      text(img_, s, {a.x - textWidth(s, 0.38) / 2, a.y + 17}, 0.38);
    }
    cv::rectangle(img_, r_, kBlack, 1);
    text(img_, title, {r_.x, r_.y - 8}, 0.5, kBlack, 1);
    text(img_, xlabel, {r_.x + r_.width / 2 - textWidth(xlabel) / 2, r_.y + r_.height + 34});
    if (!ylabel.empty()) text(img_, ylabel, {std::max(2, r_.x - 8 - textWidth(ylabel)), r_.y - 8});
  }
  void polyline(const std::vector<double>& xs, const std::vector<double>& ys, const cv::Scalar& c,
                int thick = 2, bool dots = false) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < xs.size() && i < ys.size(); ++i)
      pts.push_back(clip(map(xs[i], ys[i])));
    if (!dots && pts.size() > 1) cv::polylines(img_, pts, false, c, thick, cv::LINE_AA);
    if (dots) {
      for (const cv::Point& p : pts)
        cv::circle(img_, p, 3, c, cv::FILLED, cv::LINE_AA);
    }
  }
  void bar(double x_left, double x_right, double y, const cv::Scalar& c) {
    cv::rectangle(img_, clip(map(x_left, std::max(y0_, 0.0))), clip(map(x_right, y)), c,
                  cv::FILLED);
  }
  void vline(double x, const cv::Scalar& c) {
    cv::line(img_, map(x, y0_), map(x, y1_), c, 1, cv::LINE_AA);
  }
  void legend(const std::vector<std::string>& names, const std::vector<cv::Scalar>& colors) {
    int y = r_.y + 16;
    for (size_t i = 0; i < names.size(); ++i) {
      cv::rectangle(img_, {r_.x + 10, y - 9}, {r_.x + 22, y + 1}, colors[i % colors.size()],
                    cv::FILLED);
      text(img_, names[i], {r_.x + 28, y}, 0.4);
      y += 16;
    }
  }

 private:
  cv::Point clip(cv::Point p) const {
    return {std::clamp(p.x, r_.x, r_.x + r_.width), std::clamp(p.y, r_.y, r_.y + r_.height)};
  }
  cv::Mat& img_;
  cv::Rect r_;
  double x0_, x1_, y0_, y1_;
  bool logx_;
};

std::vector<std::string> profileNames(const EvalResults& r, std::vector<std::string>* labels) {
  std::vector<std::string> names;
  for (const StrategyCell& c : r.strategy) {
    if (std::find(names.begin(), names.end(), c.latency.name) == names.end()) {
      names.push_back(c.latency.name);
      if (labels != nullptr) labels->push_back(c.latency.label);
    }
  }
  return names;
}

const StrategyCell* cellOf(const EvalResults& r, const std::string& p, policy::HandoffStrategy s) {
  for (const StrategyCell& c : r.strategy) {
    if (c.latency.name == p && c.strategy == s) return &c;
  }
  return nullptr;
}

// Grouped bars: one group per strategy, one bar per latency profile (mean), p95 as a whisker.
bool seamBars(const EvalResults& r, const std::string& path, bool velocity) {
  std::vector<std::string> labels;
  const std::vector<std::string> profiles = profileNames(r, &labels);
  if (profiles.empty()) return false;
  const auto& strategies = allStrategies();
  const double scale = velocity ? 1.0 : 1e3;
  double ymax = 0.0;
  for (const StrategyCell& c : r.strategy) {
    const Dist& d = velocity ? c.stats.dvel : c.stats.dpos;
    ymax = std::max(ymax, d.p95 * scale);
  }
  cv::Mat img(460, 900, CV_8UC3, cv::Scalar(255, 255, 255));
  Axes ax(img, {80, 50, 790, 330}, 0.0, static_cast<double>(strategies.size()), 0.0,
          ymax * 1.1 + 1e-9);
  ax.frame(velocity ? "Seam velocity discontinuity |dv| at each handoff (bar: mean, line: p95)"
                    : "Seam position discontinuity |dp| at each handoff (bar: mean, line: p95)",
           "", velocity ? "rad/s" : "mrad", {}, false);
  const double group = 0.8 / static_cast<double>(profiles.size());
  for (size_t s = 0; s < strategies.size(); ++s) {
    for (size_t p = 0; p < profiles.size(); ++p) {
      const StrategyCell* c = cellOf(r, profiles[p], strategies[s]);
      if (c == nullptr) continue;
      const Dist& d = velocity ? c->stats.dvel : c->stats.dpos;
      const double xl = static_cast<double>(s) + 0.1 + group * static_cast<double>(p);
      ax.bar(xl, xl + group * 0.9, d.mean * scale, kPalette[p % kPalette.size()]);
      ax.polyline({xl + group * 0.45, xl + group * 0.45}, {d.mean * scale, d.p95 * scale}, kBlack,
                  1);
      ax.polyline({xl + group * 0.2, xl + group * 0.7}, {d.p95 * scale, d.p95 * scale}, kBlack, 1);
    }
    const std::string name = policy::toString(strategies[s]);
    const cv::Point at = ax.map(static_cast<double>(s) + 0.5, 0.0);
    text(img, name, {at.x - textWidth(name, 0.45) / 2, at.y + 22}, 0.45);
  }
  ax.legend(labels, kPalette);
  return cv::imwrite(path, img);
}

bool delayHist(const EvalResults& r, const std::string& path) {
  std::vector<std::string> labels;
  const std::vector<std::string> profiles = profileNames(r, &labels);
  if (profiles.empty()) return false;
  const int w = 330;
  cv::Mat img(380, 60 + w * static_cast<int>(profiles.size()) + 20, CV_8UC3,
              cv::Scalar(255, 255, 255));
  for (size_t p = 0; p < profiles.size(); ++p) {
    const StrategyCell* c = cellOf(r, profiles[p], policy::HandoffStrategy::kPrefixCopy);
    if (c == nullptr || c->stats.delay_hist.empty()) continue;
    const auto& h = c->stats.delay_hist;
    uint64_t total = 0, peak = 0;
    for (const auto& [k, n] : h) {
      total += n;
      peak = std::max(peak, n);
    }
    const double xmax = static_cast<double>(h.rbegin()->first) + 1.0;
    Axes ax(img, {60 + w * static_cast<int>(p), 40, w - 50, 270}, 0.0, std::max(xmax, 10.0), 0.0,
            1.1 * static_cast<double>(peak) / static_cast<double>(total));
    ax.frame(labels[p], "measured delay (steps)", "share", {});
    for (const auto& [k, n] : h) {
      const double x = static_cast<double>(k);
      ax.bar(x - 0.4, x + 0.4, static_cast<double>(n) / static_cast<double>(total), kPalette[p]);
    }
  }
  text(img, "Measured adoption delay (k_adopt - obs_step), prefix_copy runs", {60, 370}, 0.45);
  return cv::imwrite(path, img);
}

// Executed command of one joint around one handoff of each strategy (episode 0, uniform 3..8):
// the per-tick command (line), the replaced chunk's rows (gray dots), the new chunk's rows
// (colored dots), the adoption step (vertical line).
bool handoffPlot(const EvalResults& r, const std::string& path, const std::string& profile) {
  std::vector<const StrategyCell*> cells;
  for (policy::HandoffStrategy s : allStrategies()) {
    const StrategyCell* c = cellOf(r, profile, s);
    if (c != nullptr && !c->example.tick_seq.empty()) cells.push_back(c);
  }
  if (cells.empty()) return false;
  const int ph = 200;
  cv::Mat img(40 + static_cast<int>(cells.size()) * (ph + 60), 900, CV_8UC3,
              cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < cells.size(); ++i) {
    const EpisodeResult& ep = cells[i]->example;
    const uint32_t d = ep.dims;
    const uint32_t rr = ep.ticks_per_step;
    const auto steps = static_cast<int64_t>(ep.tick_seq.size() / rr);
    // The handoff with the fastest executed motion (first adoption left out).
    const AdoptionSeam* best = nullptr;
    uint32_t joint = 0;
    double speed = -1.0;
    for (const AdoptionSeam& s : ep.adoptions) {
      if (s.first || s.step < 13 || s.step + 13 >= steps) continue;
      for (uint32_t j = 0; j < d; ++j) {
        const size_t t = static_cast<size_t>(s.step * rr);
        const double v = std::abs(ep.cmd[(t - rr) * d + j] - ep.cmd[(t - 2 * rr) * d + j]);
        if (v > speed) {
          speed = v;
          best = &s;
          joint = j;
        }
      }
    }
    if (best == nullptr) continue;
    const int64_t a = best->step;
    const int64_t k0 = a - 12, k1 = a + 12;
    std::vector<double> xs, ys;
    double lo = 1e9, hi = -1e9;
    for (int64_t t = k0 * rr; t < k1 * rr; ++t) {
      xs.push_back(static_cast<double>(t) / rr - static_cast<double>(a));
      ys.push_back(ep.cmd[static_cast<size_t>(t) * d + joint]);
      lo = std::min(lo, ys.back());
      hi = std::max(hi, ys.back());
    }
    auto rows = [&](uint64_t seq, std::vector<double>& rx, std::vector<double>& ry) {
      for (const EpisodeResult::Chunk& c : ep.chunks) {
        if (c.seq != seq) continue;
        for (int64_t k = std::max(k0, c.start);
             k < std::min(k1, c.start + static_cast<int64_t>(c.rows)); ++k) {
          rx.push_back(static_cast<double>(k - a));
          ry.push_back(c.data[static_cast<size_t>(k - c.start) * d + joint]);
          lo = std::min(lo, ry.back());
          hi = std::max(hi, ry.back());
        }
      }
    };
    std::vector<double> ox, oy, nx, ny;
    rows(ep.tick_seq[static_cast<size_t>(a * rr - 1)], ox, oy);
    rows(ep.tick_seq[static_cast<size_t>(a * rr)], nx, ny);
    const double pad = std::max(1e-3, 0.1 * (hi - lo));
    Axes ax(img, {80, 40 + static_cast<int>(i) * (ph + 60), 790, ph}, -12.0, 12.0, lo - pad,
            hi + pad);
    char title[200];
    std::snprintf(
        title, sizeof title,
        "%s: joint %u around a handoff at step %lld (delay %lld)   |dp| %.2e rad, |dv| %.3f rad/s",
        policy::toString(cells[i]->strategy), joint, static_cast<long long>(a),
        static_cast<long long>(best->delay), best->dpos, best->dvel);
    ax.frame(title, i + 1 == cells.size() ? "steps from the adoption" : "", "rad", {});
    ax.vline(0.0, kGray);
    ax.polyline(ox, oy, kGray, 2, true);
    ax.polyline(nx, ny, kPalette[1], 2, true);
    ax.polyline(xs, ys, kPalette[0], 2);
  }
  text(img,
       "line: executed command (per tick); gray dots: replaced chunk's rows; orange dots: new "
       "chunk's rows",
       {80, img.rows - 12}, 0.42);
  return cv::imwrite(path, img);
}

bool horizonPlot(const EvalResults& all, const std::string& path, bool no_accel) {
  EvalResults r;
  for (const HorizonCell& c : all.horizon) {
    if (c.no_accel == no_accel) r.horizon.push_back(c);
  }
  if (r.horizon.empty()) return false;
  std::vector<double> ns;
  for (const HorizonCell& c : r.horizon) {
    if (std::find(ns.begin(), ns.end(), c.n) == ns.end()) ns.push_back(c.n);
  }
  std::sort(ns.begin(), ns.end());
  struct Metric {
    const char* title;
    const char* unit;
    double (*get)(const CellStats&);
  };
  const std::vector<Metric> metrics = {
      {"Goal success", "%", [](const CellStats& s) { return s.success * 100.0; }},
      {"Time to goal", "s", [](const CellStats& s) { return s.time_to_goal; }},
      {"Hold (idle) share of the episode", "%",
       [](const CellStats& s) { return s.hold_frac * 100.0; }},
      {"Seam |dp| mean", "mrad", [](const CellStats& s) { return s.dpos.mean * 1e3; }}};
  cv::Mat img(700, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t m = 0; m < metrics.size(); ++m) {
    double ymax = 0.0;
    for (const HorizonCell& c : r.horizon)
      ymax = std::max(ymax, metrics[m].get(c.stats));
    const int col = static_cast<int>(m % 2), row = static_cast<int>(m / 2);
    Axes ax(img, {80 + col * 480, 50 + row * 320, 380, 230}, ns.front() * 0.8, ns.back() * 1.25,
            0.0, ymax * 1.1 + 1e-9, true);
    ax.frame(metrics[m].title, "replan after n actions (log)", metrics[m].unit, ns);
    for (ReplanMode mode : {ReplanMode::kSync, ReplanMode::kAsync}) {
      std::vector<double> xs, ys;
      for (const HorizonCell& c : r.horizon) {
        if (c.mode != mode || metrics[m].get(c.stats) < 0) continue;  // no goal reached
        xs.push_back(c.n);
        ys.push_back(metrics[m].get(c.stats));
      }
      const cv::Scalar& color = kPalette[mode == ReplanMode::kSync ? 3 : 0];
      ax.polyline(xs, ys, color, 2);
      ax.polyline(xs, ys, color, 2, true);
    }
    if (m == 0)
      ax.legend({"synchronous", "asynchronous (prefix copy)"}, {kPalette[3], kPalette[0]});
  }
  text(img,
       no_accel ? "prefix copy vs synchronous; safety filter without acceleration limits"
                : "prefix copy vs synchronous; safety filter as configured",
       {80, img.rows - 14}, 0.45);
  return cv::imwrite(path, img);
}

}  // namespace

std::vector<std::string> writePlots(const EvalResults& r, const std::string& dir) {
  std::vector<std::string> out;
  auto note = [&out](bool ok, const std::string& p) {
    if (ok) out.push_back(p);
  };
  note(seamBars(r, dir + "/seam_position.png", false), dir + "/seam_position.png");
  note(seamBars(r, dir + "/seam_velocity.png", true), dir + "/seam_velocity.png");
  note(delayHist(r, dir + "/delay_hist.png"), dir + "/delay_hist.png");
  note(handoffPlot(r, dir + "/handoff_trajectories.png", "uniform"),
       dir + "/handoff_trajectories.png");
  note(horizonPlot(r, dir + "/horizon_sweep.png", false), dir + "/horizon_sweep.png");
  note(horizonPlot(r, dir + "/horizon_sweep_no_accel.png", true),
       dir + "/horizon_sweep_no_accel.png");
  if (!r.strategy_no_accel.empty()) {
    EvalResults v;
    v.strategy = r.strategy_no_accel;
    const std::string p = dir + "/handoff_trajectories_no_accel.png";
    note(handoffPlot(v, p, "uniform"), p);
    note(seamBars(v, dir + "/seam_position_no_accel.png", false),
         dir + "/seam_position_no_accel.png");
  }
  return out;
}

}  // namespace drift::eval
