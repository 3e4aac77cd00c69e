#include "tests/bench/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace drift::eval {

namespace {

const EpisodeResult::Chunk* findChunk(const EpisodeResult& ep, uint64_t seq) {
  if (seq == 0) return nullptr;
  auto it = std::lower_bound(ep.chunks.begin(), ep.chunks.end(), seq,
                             [](const EpisodeResult::Chunk& c, uint64_t s) { return c.seq < s; });
  return it != ep.chunks.end() && it->seq == seq ? &*it : nullptr;
}

bool covers(const EpisodeResult::Chunk& c, int64_t k) {
  return k >= c.start && k < c.start + static_cast<int64_t>(c.rows);
}

double rowValue(const EpisodeResult::Chunk& c, int64_t k, uint32_t j, uint32_t d) {
  return static_cast<double>(c.data[static_cast<size_t>(k - c.start) * d + j]);
}

// e[k * D + j]: the row executed at step k (see metrics.hpp).
std::vector<double> executedSteps(const EpisodeResult& ep) {
  const uint32_t d = ep.dims;
  const uint32_t r = ep.ticks_per_step;
  const size_t steps = ep.tick_seq.size() / r;
  std::vector<double> e(steps * d);
  for (size_t k = 0; k < steps; ++k) {
    const size_t t = k * r;
    const EpisodeResult::Chunk* c = findChunk(ep, ep.tick_seq[t]);
    const auto ks = static_cast<int64_t>(k);
    for (uint32_t j = 0; j < d; ++j) {
      e[k * d + j] = c != nullptr && covers(*c, ks) ? rowValue(*c, ks, j, d) : ep.cmd[t * d + j];
    }
  }
  return e;
}

}  // namespace

std::vector<AdoptionSeam> computeSeams(const EpisodeResult& ep,
                                       const std::vector<rt::AdoptionEvent>& events) {
  std::vector<AdoptionSeam> out;
  const uint32_t d = ep.dims;
  const uint32_t r = ep.ticks_per_step;
  if (r == 0 || d == 0) return out;
  const auto steps = static_cast<int64_t>(ep.tick_seq.size() / r);
  const std::vector<double> e = executedSteps(ep);
  const double hz = ep.action_hz;
  auto E = [&](int64_t k, uint32_t j) { return e[static_cast<size_t>(k) * d + j]; };
  auto P = [&](int64_t t, uint32_t j) { return ep.cmd[static_cast<size_t>(t) * d + j]; };
  auto jerk = [&](int64_t k) {
    if (k < 2 || k + 1 >= steps) return -1.0;
    double m = 0.0;
    for (uint32_t j = 0; j < d; ++j) {
      m = std::max(m, std::abs(E(k + 1, j) - 3.0 * E(k, j) + 3.0 * E(k - 1, j) - E(k - 2, j)));
    }
    return m * hz * hz * hz;
  };
  for (size_t i = 0; i < events.size(); ++i) {
    const rt::AdoptionEvent& ev = events[i];
    const int64_t a = ev.step;
    const int64_t ta = a * static_cast<int64_t>(r);
    if (ta < 2 || a + 1 >= steps) continue;
    AdoptionSeam s;
    s.step = a;
    s.start_step = ev.start_step;
    s.delay = ev.delay;
    s.prefix_len = ev.prefix_len;
    s.late = ev.late;
    s.first = i == 0;
    s.inside_prefix = ev.prefix_len > 0 && !ev.late && a < ev.start_step + ev.prefix_len;
    s.slope_in_prefix = s.inside_prefix && a + 1 < ev.start_step + ev.prefix_len;
    s.exec_seam_pos = ev.seam_pos;
    s.exec_seam_slope = ev.seam_slope;
    const EpisodeResult::Chunk* old = findChunk(ep, ep.tick_seq[static_cast<size_t>(ta - 1)]);
    s.replaced_chunk = old != nullptr && covers(*old, a);
    for (uint32_t j = 0; j < d; ++j) {
      double o0 = 0.0;
      double o1 = 0.0;
      if (s.replaced_chunk) {
        o0 = rowValue(*old, a, j, d);
        o1 = covers(*old, a + 1) ? rowValue(*old, a + 1, j, d) : o0;  // the executor holds
      } else {
        const double v = P(ta - 1, j) - P(ta - 2, j);  // per tick
        o0 = P(ta - 1, j) + v;
        o1 = o0 + v * r;
      }
      s.dpos = std::max(s.dpos, std::abs(E(a, j) - o0));
      s.dvel = std::max(s.dvel, std::abs((E(a + 1, j) - E(a, j)) - (o1 - o0)) * hz);
    }
    for (int64_t k = a - 1; k <= a + 1; ++k)
      s.seam_jerk = std::max(s.seam_jerk, jerk(k));
    // The new chunk's executed segment: until the next adoption or the first step it no
    // longer holds.
    int64_t b = i + 1 < events.size() ? std::min(events[i + 1].step, steps) : steps;
    for (int64_t k = a + 1; k < b; ++k) {
      if (ep.tick_seq[static_cast<size_t>(k * r)] != ev.seq) {
        b = k;
        break;
      }
    }
    if (b - 2 - (a + 2) >= 2) {
      s.interior_jerk = 0.0;
      for (int64_t k = a + 2; k <= b - 2; ++k)
        s.interior_jerk = std::max(s.interior_jerk, jerk(k));
    }
    out.push_back(s);
  }
  return out;
}

double holdSeconds(const EpisodeResult& ep) {
  const auto first =
      std::find_if(ep.tick_seq.begin(), ep.tick_seq.end(), [](uint64_t s) { return s != 0; });
  const auto n = std::count(first, ep.tick_seq.end(), uint64_t{0});
  return static_cast<double>(n) / (static_cast<double>(ep.ticks_per_step) * ep.action_hz);
}

Dist summarize(std::vector<double> v) {
  Dist d;
  d.n = v.size();
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  auto rank = [&v](double q) {
    const auto i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<size_t>(i, 1, v.size()) - 1];
  };
  d.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  d.p50 = rank(0.5);
  d.p95 = rank(0.95);
  d.max = v.back();
  return d;
}

CellStats aggregate(const std::vector<EpisodeResult>& episodes) {
  CellStats c;
  std::vector<double> dpos, dvel, sj, ratio, delay, ttg;
  double goals = 0.0, succ = 0.0, hold = 0.0, dur = 0.0, trms = 0.0;
  for (const EpisodeResult& ep : episodes) {
    ++c.episodes;
    if (!ep.error.empty()) c.errors.push_back(ep.error);
    for (const AdoptionSeam& s : ep.adoptions) {
      if (s.first) continue;
      ++c.handoffs;
      dpos.push_back(s.dpos);
      dvel.push_back(s.dvel);
      sj.push_back(s.seam_jerk);
      if (s.interior_jerk > kJerkFloor) ratio.push_back(s.seam_jerk / s.interior_jerk);
      if (s.inside_prefix) {
        ++c.inside_prefix;
        if (s.dpos != 0.0) ++c.inside_nonzero_pos;
        c.max_inside_dpos = std::max(c.max_inside_dpos, s.dpos);
        if (s.exec_seam_pos > 0.0 || (s.slope_in_prefix && s.exec_seam_slope > 0.0)) {
          ++c.exec_inside_nonzero;
        }
      }
      if (s.slope_in_prefix) {
        ++c.slope_in_prefix;
        if (s.dvel != 0.0) ++c.slope_nonzero;
      }
    }
    for (int64_t x : ep.delays) {
      delay.push_back(static_cast<double>(x));
      ++c.delay_hist[x];
    }
    for (double t : ep.time_to_goal_s)
      ttg.push_back(t);
    trms += ep.tracking_rms;
    c.tracking_max = std::max(c.tracking_max, ep.tracking_max);
    c.underruns += ep.underruns;
    c.late += ep.late_accepted + ep.late_rejected;
    c.safety_clamps += ep.safety_clamps;
    c.faults += ep.faults;
    c.prefix_short += ep.prefix_short;
    c.prefix_mismatch += ep.prefix_mismatch;
    c.publish_rejected += ep.publish_rejected;
    c.requests += ep.requests;
    c.goals_target = ep.goals_target;
    goals += ep.goals_reached;
    succ += ep.success ? 1.0 : 0.0;
    hold += ep.hold_s;
    dur += ep.duration_s;
  }
  c.dpos = summarize(dpos);
  c.dvel = summarize(dvel);
  c.seam_jerk = summarize(sj);
  c.jerk_ratio = summarize(ratio);
  c.delay = summarize(delay);
  if (c.episodes > 0) {
    const double n = c.episodes;
    c.tracking_rms = trms / n;
    c.goals_mean = goals / n;
    c.success = succ / n;
    c.hold_s = hold / n;
    c.duration_s = dur / n;
    c.hold_frac = dur > 0 ? hold / dur : 0.0;
  }
  c.time_to_goal =
      ttg.empty() ? -1.0
                  : std::accumulate(ttg.begin(), ttg.end(), 0.0) / static_cast<double>(ttg.size());
  return c;
}

}  // namespace drift::eval
