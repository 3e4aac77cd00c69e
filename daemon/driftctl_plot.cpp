// driftctl plot: PNG plots drawn with OpenCV (no plotting library on the robot PC).
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "base/clock.hpp"
#include "daemon/driftctl_commands.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

namespace {

const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrey(200, 200, 200);
const cv::Scalar kBlue(180, 90, 20);
const cv::Scalar kRed(40, 40, 210);
const cv::Scalar kGreen(60, 150, 40);

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::abs(v) >= 100 || v == std::floor(v) ? "%.0f" : "%.3g", v);
  return b;
}

// One plot area with data ranges; maps data coordinates to pixels and draws its frame.
class Panel {
 public:
  Panel(cv::Mat& img, cv::Rect area, double x0, double x1, double y0, double y1)
      : img_(img),
        a_(area),
        x0_(x0),
        x1_(x1 > x0 ? x1 : x0 + 1),
        y0_(y0),
        y1_(y1 > y0 ? y1 : y0 + 1) {}

  cv::Point px(double x, double y) const {
    const double fx = (x - x0_) / (x1_ - x0_);
    const double fy = (y - y0_) / (y1_ - y0_);
    return {a_.x + static_cast<int>(std::lround(fx * a_.width)),
            a_.y + a_.height - static_cast<int>(std::lround(fy * a_.height))};
  }

  void frame(const std::string& title, const std::string& xlabel, const std::string& ylabel) {
    for (int i = 0; i <= 4; ++i) {
      const double y = y0_ + (y1_ - y0_) * i / 4.0;
      const double x = x0_ + (x1_ - x0_) * i / 4.0;
      cv::line(img_, px(x0_, y), px(x1_, y), kGrey, 1);
      cv::line(img_, px(x, y0_), px(x, y1_), kGrey, 1);
      text(fmt(y), px(x0_, y) + cv::Point(-58, 4), 0.4);
      text(fmt(x), px(x, y0_) + cv::Point(-10, 16), 0.4);
    }
    cv::rectangle(img_, a_, kBlack, 1);
    text(title, {a_.x, a_.y - 10}, 0.55);
    text(xlabel, {a_.x + a_.width / 2 - 40, a_.y + a_.height + 34}, 0.45);
    text(ylabel, {a_.x - 58, a_.y - 10 + (title.empty() ? 0 : -16)}, 0.4);
  }

  void text(const std::string& s, cv::Point at, double scale, cv::Scalar c = kBlack) {
    cv::putText(img_, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
  }

 private:
  cv::Mat& img_;
  cv::Rect a_;
  double x0_, x1_, y0_, y1_;
};

bool save(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) {
    std::fprintf(stderr, "driftctl: cannot write '%s'\n", path.c_str());
    return false;
  }
  std::printf("wrote %s\n", path.c_str());
  return true;
}

bool plotLateness(const rt::TelemetrySnapshot& s, const std::string& path) {
  uint32_t last = 0;
  for (uint32_t i = 0; i < rt::kLatencyBins; ++i)
    if (s.lateness_hist[i] != 0) last = i;
  const uint32_t n = std::max<uint32_t>(last + 1, 50);
  double top = 1.0;
  for (uint32_t i = 0; i < n; ++i)
    top = std::max(top, std::log10(static_cast<double>(s.lateness_hist[i]) + 1.0));
  cv::Mat img(480, 800, CV_8UC3, cv::Scalar(255, 255, 255));
  Panel p(img, {80, 60, 690, 350}, 0, n, 0, std::ceil(top));
  p.frame("wake-up lateness: p50 " + fmt(s.lateness.p50_us) + " us, p99 " + fmt(s.lateness.p99_us) +
              " us, max " + fmt(s.lateness.max_us) + " us (" + std::to_string(s.lateness.samples) +
              " ticks)",
          "lateness [us], 1 us bins (last bin: >= 1023 us)", "log10(n+1)");
  for (uint32_t i = 0; i < n; ++i) {
    if (s.lateness_hist[i] == 0) continue;
    const double h = std::log10(static_cast<double>(s.lateness_hist[i]) + 1.0);
    cv::rectangle(img, p.px(i, 0), p.px(i + 1, h), kBlue, cv::FILLED);
  }
  return save(path, img);
}

bool plotDelays(const rt::ShmSegment& seg, const std::string& path) {
  const auto ev = rt::readAdoptions(*seg.telemetry(), 0);
  cv::Mat img(480, 800, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = 0, x1 = 1, ymax = 1;
  if (!ev.empty()) {
    x0 = static_cast<double>(ev.front().step);
    x1 = static_cast<double>(ev.back().step);
    for (const auto& e : ev)
      ymax = std::max({ymax, static_cast<double>(e.delay), static_cast<double>(e.prefix_len)});
  }
  Panel p(img, {80, 60, 690, 350}, x0, x1, 0, std::ceil(ymax * 1.1));
  p.frame("measured delay at adoption (" + std::to_string(ev.size()) +
              " adoptions; red = late, green = committed prefix L)",
          "action step k at adoption", "steps");
  for (size_t i = 0; i < ev.size(); ++i) {
    const auto x = static_cast<double>(ev[i].step);
    if (i > 0) {
      cv::line(img, p.px(static_cast<double>(ev[i - 1].step), static_cast<double>(ev[i - 1].delay)),
               p.px(x, static_cast<double>(ev[i].delay)), kBlue, 1, cv::LINE_AA);
    }
    cv::circle(img, p.px(x, static_cast<double>(ev[i].prefix_len)), 2, kGreen, cv::FILLED);
    cv::circle(img, p.px(x, static_cast<double>(ev[i].delay)), 3, ev[i].late ? kRed : kBlue,
               cv::FILLED, cv::LINE_AA);
  }
  if (ev.empty()) p.text("no chunk adopted yet", {300, 240}, 0.7, kRed);
  return save(path, img);
}

bool plotJoints(const rt::ShmSegment& seg, const CtlOptions& o, const std::string& path) {
  // Record a window of (q, q_cmd) from the StateBoard at ~200 Hz.
  const rt::StateBoard board(seg.state());
  std::vector<double> t;
  std::vector<std::vector<double>> q, c;
  uint32_t n = 0;
  const int64_t t0 = base::monotonicNs();
  const auto samples = static_cast<int>(o.window_s * 200.0);
  for (int i = 0; i < samples; ++i) {
    rt::StateSnapshot s;
    if (board.read(s)) {
      if (n == 0) {
        n = s.state.joints;
        q.assign(n, {});
        c.assign(n, {});
      }
      t.push_back(static_cast<double>(base::monotonicNs() - t0) / 1e9);
      for (uint32_t j = 0; j < n && j < s.state.joints; ++j) {
        q[j].push_back(s.state.position[j]);
        c[j].push_back(s.command[j]);
      }
    }
    ::usleep(5000);
  }
  if (n == 0 || t.empty()) {
    std::fprintf(stderr, "driftctl: the StateBoard holds no state; no joint plot\n");
    return false;
  }
  const int cols = n > 3 ? 2 : 1;
  const int rows =
      static_cast<int>((n + static_cast<uint32_t>(cols) - 1) / static_cast<uint32_t>(cols));
  const int pw = 560, ph = 200;
  cv::Mat img(rows * (ph + 90) + 40, cols * (pw + 120) + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  for (uint32_t j = 0; j < n; ++j) {
    const auto [lo_q, hi_q] = std::minmax_element(q[j].begin(), q[j].end());
    const auto [lo_c, hi_c] = std::minmax_element(c[j].begin(), c[j].end());
    double lo = std::min(*lo_q, *lo_c), hi = std::max(*hi_q, *hi_c);
    const double pad = std::max(1e-3, (hi - lo) * 0.1);
    lo -= pad;
    hi += pad;
    const int col = static_cast<int>(j) % cols, row = static_cast<int>(j) / cols;
    Panel p(img, {90 + col * (pw + 120), 50 + row * (ph + 90), pw, ph}, 0, t.back(), lo, hi);
    p.frame(jointName(o, j) + ": measured q (blue) vs commanded q_cmd (red)", "t [s]", "rad");
    for (size_t i = 1; i < t.size(); ++i) {
      cv::line(img, p.px(t[i - 1], c[j][i - 1]), p.px(t[i], c[j][i]), kRed, 2, cv::LINE_AA);
      cv::line(img, p.px(t[i - 1], q[j][i - 1]), p.px(t[i], q[j][i]), kBlue, 1, cv::LINE_AA);
    }
  }
  return save(path, img);
}

}  // namespace

int cmdPlot(const rt::ShmSegment& seg, const CtlOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "driftctl: cannot create '%s': %s\n", o.out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  const std::string dir = o.out_dir + "/";
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg);
  bool ok = plotLateness(s, dir + "lateness_hist.png");
  ok = plotDelays(seg, dir + "delays.png") && ok;
  ok = plotJoints(seg, o, dir + "joints.png") && ok;
  return ok ? 0 : 1;
}

}  // namespace drift::daemon
