#include "rt/telemetry.hpp"
#include "base/clock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include <time.h>

namespace drift::rt {

const char* governorTriggerName(uint32_t bits) {
  switch (bits & (kGovernorTriggerDelay | kGovernorTriggerExpiry)) {
    case kGovernorTriggerDelay:
      return "delay";
    case kGovernorTriggerExpiry:
      return "prefix_expiry";
    case kGovernorTriggerDelay | kGovernorTriggerExpiry:
      return "delay+prefix_expiry";
    default:
      return "none";
  }
}

LatencySummary summarizeHistogram(const uint64_t* bins, uint32_t n_bins, double max_us) {
  LatencySummary s;
  for (uint32_t i = 0; i < n_bins; ++i)
    s.samples += bins[i];
  s.max_us = max_us;
  if (s.samples == 0) return s;
  auto quantile = [&](double q) {
    const auto target = static_cast<uint64_t>(std::ceil(q * static_cast<double>(s.samples)));
    uint64_t cum = 0;
    for (uint32_t i = 0; i < n_bins; ++i) {
      cum += bins[i];
      if (cum >= std::max<uint64_t>(target, 1))
        return std::min<double>(i + 1.0, std::max(max_us, 1.0));
    }
    return static_cast<double>(n_bins);
  };
  s.p50_us = quantile(0.50);
  s.p99_us = quantile(0.99);
  s.p999_us = quantile(0.999);
  return s;
}

std::vector<AdoptionEvent> readAdoptions(const TelemetryBlock& t, uint64_t since) {
  std::vector<AdoptionEvent> out;
  const uint64_t count = t.adoption_count.load(std::memory_order_acquire);
  uint64_t first = since + 1;
  if (count >= kAdoptionLog && first + kAdoptionLog <= count) first = count - kAdoptionLog + 1;
  for (uint64_t idx = first; idx <= count; ++idx) {
    const AdoptionRecord& r = t.adoptions[(idx - 1) % kAdoptionLog];
    if (r.index.load(std::memory_order_acquire) != idx) continue;  // being rewritten
    AdoptionEvent e;
    e.index = idx;
    e.seq = r.seq.load(std::memory_order_relaxed);
    e.step = r.step.load(std::memory_order_relaxed);
    e.obs_step = r.obs_step.load(std::memory_order_relaxed);
    e.start_step = r.start_step.load(std::memory_order_relaxed);
    e.delay = r.delay.load(std::memory_order_relaxed);
    e.late = r.late.load(std::memory_order_relaxed) != 0;
    e.prefix_len = r.prefix_len.load(std::memory_order_relaxed);
    e.seam_pos = r.seam_pos.load(std::memory_order_relaxed);
    e.seam_slope = r.seam_slope.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (r.index.load(std::memory_order_relaxed) != idx) continue;
    out.push_back(e);
  }
  return out;
}

uint64_t HalCounters::get(const std::string& name, uint64_t missing) const {
  for (const HalCounterValue& c : counters) {
    if (c.name == name) return c.value;
  }
  return missing;
}

HalCounters readHalCounters(const TelemetryBlock& t) {
  HalCounters out;
  const HalCounterTable& tab = t.hal;
  // acquire: pairs with the exporter's release of count (names and kinds are written).
  const uint32_t n = std::min(tab.count.load(std::memory_order_acquire), kHalCounterSlots);
  if (n == 0) return out;
  out.hal.assign(tab.hal_name, strnlen(tab.hal_name, sizeof tab.hal_name));
  out.refused = tab.refused.load(std::memory_order_relaxed);  // relaxed: a statistic
  out.updates = tab.updates.load(std::memory_order_relaxed);  // relaxed: a statistic
  out.counters.reserve(n);
  for (uint32_t i = 0; i < n; ++i) {
    const HalCounterSlot& s = tab.slots[i];
    HalCounterValue v;
    v.name.assign(s.name, strnlen(s.name, sizeof s.name));
    v.value = s.value.load(std::memory_order_relaxed);  // relaxed: independent statistics
    v.kind = s.kind;
    out.counters.push_back(std::move(v));
  }
  return out;
}

std::string halAnomalies(const HalCounters& h, size_t max_items) {
  std::string out;
  size_t shown = 0, more = 0;
  for (const HalCounterValue& c : h.counters) {
    if ((c.kind != 0 && c.kind != 2) || c.value == 0) continue;  // count / recovery only
    if (shown == max_items) {
      ++more;
      continue;
    }
    out += (out.empty() ? "" : " ") + c.name + " " + std::to_string(c.value);
    ++shown;
  }
  if (more > 0) out += " +" + std::to_string(more) + " more";
  return out;
}

GovernorSnapshot readGovernor(const TelemetryBlock& t) {
  const GovernorTelemetry& g = t.governor;
  constexpr auto r = std::memory_order_relaxed;  // relaxed: single-writer statistics
  GovernorSnapshot s;
  s.configured = g.configured.load(r) != 0;
  s.on_excess = static_cast<GovernorMode>(g.on_excess.load(r));
  s.mode = static_cast<GovernorMode>(g.mode.load(r));
  s.max_offset_steps = g.max_offset_steps.load(r);
  s.d_est = g.d_est.load(r);
  s.last_trigger = g.last_trigger.load(r);
  s.last_excess_delay = g.last_excess_delay.load(r);
  s.last_excess_step = g.last_excess_step.load(r);
  s.episodes = g.episodes.load(r);
  s.hold = g.hold.load(r);
  s.slow = g.slow.load(r);
  s.sync = g.sync.load(r);
  s.delay_triggers = g.delay_triggers.load(r);
  s.expiry_triggers = g.expiry_triggers.load(r);
  return s;
}

TelemetrySnapshot snapshotTelemetry(const ShmSegment& seg) {
  const TelemetryBlock& t = *seg.telemetry();
  const SegmentHeader& h = *seg.header();
  constexpr auto r = std::memory_order_relaxed;
  TelemetrySnapshot s;
  s.ticks = t.ticks.load(r);
  s.overruns = t.overruns.load(r);
  s.max_consecutive_overruns = t.max_consecutive_overruns.load(r);
  s.underruns = t.underruns.load(r);
  s.underrun_ticks = t.underrun_ticks.load(r);
  s.adopted = t.adopted.load(r);
  s.late_accepted = t.late_accepted.load(r);
  s.late_rejected = t.late_rejected.load(r);
  s.hal_read_errors = t.hal_read_errors.load(r);
  s.hal_write_errors = t.hal_write_errors.load(r);
  s.safety_clamps = t.safety_clamps.load(r);
  s.nonfinite_blocked = t.nonfinite_blocked.load(r);
  s.faults = t.faults.load(r);
  s.resets = t.resets.load(r);
  s.published = t.published.load(r);
  s.lifecycle = static_cast<Lifecycle>(t.lifecycle.load(r));
  s.fault = static_cast<FaultCode>(t.fault_code.load(r));
  s.current_step = t.current_step.load(r);
  s.current_seq = t.current_seq.load(r);
  s.current_epoch = t.current_epoch.load(r);
  s.last_delay = t.last_delay.load(r);
  s.last_tick_ns = t.last_tick_ns.load(r);
  s.start_ns = t.start_ns.load(r);
  s.motor_hz = t.motor_hz.load(r);
  s.max_tracking_error = t.max_tracking_error.load(r);
  s.seams_inside_prefix = t.seams_inside_prefix.load(r);
  s.seams_inside_nonzero = t.seams_inside_nonzero.load(r);
  s.max_seam_inside_prefix = t.max_seam_inside_prefix.load(r);
  s.seams_outside_prefix = t.seams_outside_prefix.load(r);
  s.max_seam_outside_prefix = t.max_seam_outside_prefix.load(r);
  for (uint32_t i = 0; i < kRejectReasons; ++i) {
    s.rejected[i] = t.rejected[i].load(r);
    s.publish_rejected[i] = t.publish_rejected[i].load(r);
  }
  for (uint32_t i = 0; i < kLatencyBins; ++i)
    s.lateness_hist[i] = t.lateness_hist[i].load(r);
  s.lateness = summarizeHistogram(s.lateness_hist.data(), kLatencyBins,
                                  static_cast<double>(t.max_lateness_ns.load(r)) / 1000.0);
  s.writer_pid = h.writer_pid.load(r);
  s.lease_count = h.lease_count.load(r);
  s.lease_token = h.lease_token.load(r);
  s.lease_timeout_ns = h.lease_timeout_ns.load(r);
  {
    const int64_t hb = h.writer_heartbeat_ns.load(r);
    s.writer_heartbeat_age_ns = hb == 0 ? -1 : base::monotonicNs() - hb;
  }
  s.governor = readGovernor(t);
  s.hal = readHalCounters(t);
  return s;
}

namespace {
// A JSON string literal (HAL counter names come from joint names of the config).
std::string quoted(const std::string& in) {
  std::string o = "\"";
  for (const char c : in) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      o += buf;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

void governorJson(std::ostringstream& os, const GovernorSnapshot& g) {
  os << "\"governor\":{\"configured\":" << (g.configured ? "true" : "false") << ",\"on_excess\":\""
     << (g.configured ? toString(g.on_excess) : "none") << "\",\"mode\":\"" << toString(g.mode)
     << "\",\"max_offset_steps\":" << g.max_offset_steps << ",\"d_est\":" << g.d_est
     << ",\"episodes\":" << g.episodes << ",\"hold\":" << g.hold << ",\"slow\":" << g.slow
     << ",\"sync\":" << g.sync << ",\"delay_triggers\":" << g.delay_triggers
     << ",\"expiry_triggers\":" << g.expiry_triggers << ",\"last_trigger\":\""
     << governorTriggerName(g.last_trigger)
     << "\",\"last_excess_delay_steps\":" << g.last_excess_delay
     << ",\"last_excess_step\":" << g.last_excess_step << "}";
}

void halJson(std::ostringstream& os, const HalCounters& h) {
  os << "\"hal_counters\":{\"hal\":" << quoted(h.hal) << ",\"refused\":" << h.refused
     << ",\"updates\":" << h.updates << ",\"counters\":{";
  bool first = true;
  for (const HalCounterValue& c : h.counters) {
    os << (first ? "" : ",") << quoted(c.name) << ":";
    if (c.kind == 1) {
      os << c.signedValue();
    } else {
      os << c.value;
    }
    first = false;
  }
  os << "}}";
}

void reasons(std::ostringstream& os, const char* key,
             const std::array<uint64_t, kRejectReasons>& a) {
  os << "\"" << key << "\":{";
  bool first = true;
  for (uint32_t i = 1; i < kRejectReasons; ++i) {
    const char* name = toString(static_cast<RejectReason>(i));
    if (std::string(name) == "unknown") continue;
    os << (first ? "" : ",") << "\"" << name << "\":" << a[i];
    first = false;
  }
  os << "}";
}
}  // namespace

std::string toJson(const TelemetrySnapshot& s, const std::vector<AdoptionEvent>& adoptions) {
  std::ostringstream os;
  os.precision(9);
  os << "{";
  os << "\"lifecycle\":\"" << toString(s.lifecycle) << "\",\"fault\":\"" << toString(s.fault)
     << "\",";
  os << "\"ticks\":" << s.ticks << ",\"motor_hz\":" << s.motor_hz << ",\"overruns\":" << s.overruns
     << ",\"max_consecutive_overruns\":" << s.max_consecutive_overruns
     << ",\"underruns\":" << s.underruns << ",\"underrun_ticks\":" << s.underrun_ticks
     << ",\"chunks_published\":" << s.published << ",\"chunks_adopted\":" << s.adopted
     << ",\"late_accepted\":" << s.late_accepted << ",\"late_rejected\":" << s.late_rejected
     << ",\"hal_read_errors\":" << s.hal_read_errors
     << ",\"hal_write_errors\":" << s.hal_write_errors << ",\"safety_clamps\":" << s.safety_clamps
     << ",\"nonfinite_blocked\":" << s.nonfinite_blocked << ",\"faults\":" << s.faults
     << ",\"resets\":" << s.resets << ",\"current_step\":" << s.current_step
     << ",\"current_seq\":" << s.current_seq << ",\"epoch\":" << s.current_epoch
     << ",\"last_delay_steps\":" << s.last_delay
     << ",\"max_tracking_error_rad\":" << s.max_tracking_error << ",\"writer_pid\":" << s.writer_pid
     << ",\"writer_leases\":" << s.lease_count << ",\"lease_token\":" << s.lease_token
     << ",\"writer_heartbeat_age_ns\":" << s.writer_heartbeat_age_ns << ",";
  reasons(os, "rejected_at_adoption", s.rejected);
  os << ",";
  reasons(os, "rejected_at_publish", s.publish_rejected);
  os << ",\"lateness_us\":{\"samples\":" << s.lateness.samples << ",\"p50\":" << s.lateness.p50_us
     << ",\"p99\":" << s.lateness.p99_us << ",\"p999\":" << s.lateness.p999_us
     << ",\"max\":" << s.lateness.max_us << ",\"histogram\":{";
  bool first = true;
  for (uint32_t i = 0; i < kLatencyBins; ++i) {
    if (s.lateness_hist[i] == 0) continue;
    os << (first ? "" : ",") << "\"" << i << "\":" << s.lateness_hist[i];
    first = false;
  }
  os << "}},\"delays\":{";
  // Distribution of measured adoption delays (steps) over the recent adoption log.
  std::array<uint64_t, 64> dh{};
  for (const auto& a : adoptions)
    dh[static_cast<size_t>(std::clamp<int64_t>(a.delay, 0, 63))]++;
  first = true;
  for (size_t i = 0; i < dh.size(); ++i) {
    if (dh[i] == 0) continue;
    os << (first ? "" : ",") << "\"" << i << "\":" << dh[i];
    first = false;
  }
  os << "},\"seams\":{\"inside_prefix\":" << s.seams_inside_prefix
     << ",\"inside_prefix_nonzero\":" << s.seams_inside_nonzero
     << ",\"max_inside_prefix\":" << s.max_seam_inside_prefix
     << ",\"outside_prefix\":" << s.seams_outside_prefix
     << ",\"max_outside_prefix\":" << s.max_seam_outside_prefix << "},";
  governorJson(os, s.governor);
  os << ",";
  halJson(os, s.hal);
  os << "}";
  return os.str();
}

}  // namespace drift::rt
