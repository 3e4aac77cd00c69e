#include "daemon/driftctl_commands.hpp"

#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cstring>
#include <vector>

#include "base/clock.hpp"
#include "rt/state_board.hpp"
#include "rt/telemetry.hpp"

namespace drift::daemon {

namespace {

void sleepS(double s) {
  ::usleep(static_cast<useconds_t>(s * 1e6));
}

struct Rates {
  double tick_hz = 0.0;
  bool supervisor_alive = false;
};

// Two samples 200 ms apart: the executor's tick rate and whether the supervisor still beats.
Rates measureRates(const rt::ShmSegment& seg) {
  const auto* t = seg.telemetry();
  const auto* h = seg.header();
  // relaxed: monotonic counters, sampled for a rate only.
  const uint64_t t1 = t->ticks.load(std::memory_order_relaxed);
  const uint64_t hb1 = h->daemon_heartbeat.load(std::memory_order_relaxed);
  const int64_t n1 = base::monotonicNs();
  sleepS(0.2);
  const uint64_t t2 = t->ticks.load(std::memory_order_relaxed);
  const uint64_t hb2 = h->daemon_heartbeat.load(std::memory_order_relaxed);
  const int64_t n2 = base::monotonicNs();
  Rates r;
  r.tick_hz = static_cast<double>(t2 - t1) / (static_cast<double>(n2 - n1) / 1e9);
  r.supervisor_alive = hb2 != hb1;
  return r;
}

std::string reasonsLine(const std::array<uint64_t, rt::kRejectReasons>& a) {
  std::string s;
  for (uint32_t i = 1; i < rt::kRejectReasons; ++i) {
    if (a[i] == 0) continue;
    s += std::string(s.empty() ? "" : "  ") + rt::toString(static_cast<rt::RejectReason>(i)) + " " +
         std::to_string(a[i]);
  }
  return s.empty() ? "none" : s;
}

void printScreen(const rt::ShmSegment& seg, const CtlOptions& o, const Rates& rates,
                 std::FILE* out) {
  const rt::SegmentHeader& h = *seg.header();
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg);
  const auto adoptions = rt::readAdoptions(*seg.telemetry(), 0);
  const bool alive = processAlive(h.owner_pid);
  std::fprintf(out, "driftd %s  pid %u (%s, supervisor %s)\n", seg.name().c_str(), h.owner_pid,
               alive ? "running" : "NOT RUNNING", rates.supervisor_alive ? "alive" : "silent");
  std::fprintf(out, "  geometry   %u joints, H=%u rows, %u slots, %.0f Hz x %u = %.0f Hz motor\n",
               h.joints, h.horizon, h.capacity, h.action_hz, h.ticks_per_step,
               h.action_hz * h.ticks_per_step);
  std::fprintf(out, "  state      %-8s fault %-14s faults %" PRIu64 "  resets %" PRIu64 "\n",
               rt::toString(s.lifecycle), rt::toString(s.fault), s.faults, s.resets);
  std::fprintf(
      out, "  rates      %.1f ticks/s  ticks %" PRIu64 "  step %" PRId64 "  epoch %" PRIu64 "\n",
      rates.tick_hz, s.ticks, s.current_step, s.current_epoch);
  std::fprintf(out,
               "  lateness   p50 %.0f us  p99 %.0f us  p99.9 %.0f us  max %.0f us  (%" PRIu64
               " samples)  overruns %" PRIu64 " (max consecutive %" PRIu64 ")\n",
               s.lateness.p50_us, s.lateness.p99_us, s.lateness.p999_us, s.lateness.max_us,
               s.lateness.samples, s.overruns, s.max_consecutive_overruns);
  if (adoptions.empty()) {
    std::fprintf(out, "  delays     none measured yet\n");
  } else {
    std::vector<int64_t> d;
    for (const auto& a : adoptions)
      d.push_back(a.delay);
    std::sort(d.begin(), d.end());
    std::fprintf(out,
                 "  delays     last %" PRId64 " steps  recent %zu: min %" PRId64 "  median %" PRId64
                 "  max %" PRId64 " steps\n",
                 s.last_delay, d.size(), d.front(), d[d.size() / 2], d.back());
  }
  std::fprintf(out,
               "  chunks     published %" PRIu64 "  adopted %" PRIu64 "  executing seq %" PRIu64
               "  late accepted %" PRIu64 " / rejected %" PRIu64 "  underruns %" PRIu64 " (%" PRIu64
               " ticks)\n",
               s.published, s.adopted, s.current_seq, s.late_accepted, s.late_rejected, s.underruns,
               s.underrun_ticks);
  std::fprintf(out, "  rejected   at adoption: %s\n", reasonsLine(s.rejected).c_str());
  std::fprintf(out, "             at publish:  %s\n", reasonsLine(s.publish_rejected).c_str());
  std::fprintf(out,
               "  writer     pid %" PRIu64 "  token %" PRIu64 " (%s)  leases %" PRIu64
               "  heartbeat %.0f ms ago (timeout %.0f ms)\n",
               s.writer_pid, s.lease_token,
               s.lease_token == 0 ? "free"
               : s.writer_heartbeat_age_ns >= 0 &&
                       s.writer_heartbeat_age_ns <=
                           (s.lease_timeout_ns > 0 ? s.lease_timeout_ns : 1'000'000'000)
                   ? "held"
                   : "expired",
               s.lease_count, static_cast<double>(s.writer_heartbeat_age_ns) / 1e6,
               static_cast<double>(s.lease_timeout_ns) / 1e6);
  std::fprintf(out,
               "  safety     clamps %" PRIu64 "  non-finite blocked %" PRIu64
               "  max tracking error %.4f rad  HAL errors read %" PRIu64 " write %" PRIu64 "\n",
               s.safety_clamps, s.nonfinite_blocked, s.max_tracking_error, s.hal_read_errors,
               s.hal_write_errors);
  if (s.governor.configured) {
    const rt::GovernorSnapshot& g = s.governor;
    std::fprintf(out,
                 "  governor   %s (on excess: %s, max offset %u, d_est %u)  episodes %" PRIu64
                 "  hold %" PRIu64 "  slow %" PRIu64 "  sync %" PRIu64 "  triggers: delay %" PRIu64
                 " prefix expiry %" PRIu64 "  last excess %" PRId64 " steps (%s)\n",
                 rt::toString(g.mode), rt::toString(g.on_excess), g.max_offset_steps, g.d_est,
                 g.episodes, g.hold, g.slow, g.sync, g.delay_triggers, g.expiry_triggers,
                 g.last_excess_delay, rt::governorTriggerName(g.last_trigger));
  }
  if (!s.hal.counters.empty()) {
    const std::string anomalies = rt::halAnomalies(s.hal, 1000);
    std::fprintf(out, "  hal        %s: %zu counters%s%s\n", s.hal.hal.c_str(),
                 s.hal.counters.size(), anomalies.empty() ? ", none non-zero beyond traffic" : "",
                 s.hal.refused > 0 ? " (some not exported)" : "");
    for (const rt::HalCounterValue& c : s.hal.counters) {
      if (c.value == 0 && c.kind != 3) continue;  // zero anomalies and gauges stay quiet
      if (c.kind == 1) {
        std::fprintf(out, "             %-40s %" PRId64 "\n", c.name.c_str(), c.signedValue());
      } else {
        std::fprintf(out, "             %-40s %" PRIu64 "\n", c.name.c_str(), c.value);
      }
    }
  }
  rt::StateSnapshot st;
  if (rt::StateBoard(seg.state()).read(st)) {
    std::fprintf(out, "  joints     %-16s %10s %10s %10s\n", "name", "q", "q_cmd", "dq");
    for (uint32_t j = 0; j < st.state.joints; ++j) {
      std::fprintf(out, "             %-16s %10.4f %10.4f %10.4f\n", jointName(o, j).c_str(),
                   st.state.position[j], st.command[j], st.state.velocity[j]);
    }
  }
}

}  // namespace

std::string jointName(const CtlOptions& o, uint32_t j) {
  return j < o.joint_names.size() ? o.joint_names[j] : "j" + std::to_string(j);
}

Result<rt::ShmSegment> openSegment(const std::string& name, bool writable) {
  auto seg = rt::ShmSegment::open(name, writable);
  if (seg) return seg;
  std::string hint;
  if (seg.error().find("Permission denied") != std::string::npos) {
    hint = writable ? " (estop/reset write the command mailbox: they need group write access, "
                      "queue.mode 0660, as a member of queue.group)"
                    : " (observing needs group read access: be a member of queue.group)";
  } else if (seg.error().find("No such file") != std::string::npos) {
    hint = " (is driftd running? pass --shm-name or --config of the instance)";
  }
  return makeError(seg.error() + hint);
}

int cmdStatus(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out) {
  printScreen(seg, o, measureRates(seg), out);
  return processAlive(seg.header()->owner_pid) ? 0 : 3;
}

int cmdWatch(const rt::ShmSegment& seg, const CtlOptions& o) {
  const bool tty = isatty(STDOUT_FILENO) != 0;
  for (int i = 0; o.count == 0 || i < o.count; ++i) {
    const Rates r = measureRates(seg);  // takes 200 ms of the period
    if (tty) std::fputs("\033[H\033[2J", stdout);
    printScreen(seg, o, r, stdout);
    if (!tty) std::fputs("--\n", stdout);
    std::fflush(stdout);
    if (!processAlive(seg.header()->owner_pid)) return 3;
    if (o.count == 0 || i + 1 < o.count) sleepS(std::max(0.0, o.interval_s - 0.2));
  }
  return 0;
}

int cmdStats(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out) {
  const rt::SegmentHeader& h = *seg.header();
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg);
  const auto adoptions = rt::readAdoptions(*seg.telemetry(), 0);
  if (!o.json) {
    std::fprintf(out,
                 "lifecycle %s\nfault %s\nticks %" PRIu64 "\nadopted %" PRIu64
                 "\npublished %" PRIu64 "\nunderruns %" PRIu64 "\noverruns %" PRIu64
                 "\nfaults %" PRIu64 "\nresets %" PRIu64 "\nlateness_p99_us %.0f\n",
                 rt::toString(s.lifecycle), rt::toString(s.fault), s.ticks, s.adopted, s.published,
                 s.underruns, s.overruns, s.faults, s.resets, s.lateness.p99_us);
    return 0;
  }
  std::fprintf(out,
               "{\"shm\":\"%s\",\"owner_pid\":%u,\"owner_alive\":%s,\"daemon_heartbeat\":%" PRIu64
               ",\"mailbox_seq\":%" PRIu64 ",\"mailbox_ack\":%" PRIu64 ",\"telemetry\":%s}\n",
               seg.name().c_str(), h.owner_pid, processAlive(h.owner_pid) ? "true" : "false",
               h.daemon_heartbeat.load(std::memory_order_relaxed),
               h.mailbox_seq.load(std::memory_order_relaxed),
               h.mailbox_ack.load(std::memory_order_relaxed), rt::toJson(s, adoptions).c_str());
  return 0;
}

int cmdDumpChunk(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out) {
  const rt::SegmentHeader& h = *seg.header();
  const uint32_t dims = seg.dims();
  std::vector<float> rows(static_cast<size_t>(seg.horizon()) * dims);
  std::vector<uint8_t> mask(dims);
  for (int attempt = 0; attempt < 200; ++attempt) {
    // seq_cst: the executor publishes the held slot with a seq_cst store (hazard rule).
    const uint32_t slot = h.hazard[0].load(std::memory_order_seq_cst);
    // relaxed: telemetry; the generation check below is what protects the copy.
    const uint64_t cur = seg.telemetry()->current_seq.load(std::memory_order_relaxed);
    if (cur == 0 || slot == rt::kNoSlot || slot >= seg.capacity()) {
      std::fprintf(stderr,
                   "driftctl: no chunk is being executed right now (the executor waits or "
                   "holds its safe state)\n");
      return 1;
    }
    const rt::SlotHeader* s = seg.slot(slot);
    // acquire: pairs with the writer's release of the even generation (payload visible).
    const uint64_t gen = s->generation.load(std::memory_order_acquire);
    struct {
      uint64_t seq, epoch;
      int64_t start_step, obs_step;
      uint32_t rows, dims, prefix_len, exec_offset;
    } meta{s->seq,  s->epoch, s->start_step, s->obs_step,
           s->rows, s->dims,  s->prefix_len, s->exec_offset};
    const uint32_t n_rows = std::min(meta.rows, seg.horizon());
    std::memcpy(rows.data(), seg.slotRows(slot), sizeof(float) * n_rows * dims);
    std::memcpy(mask.data(), seg.slotMask(slot), dims);
    // Orders the copies before the generation re-check (seqlock reader).
    std::atomic_thread_fence(std::memory_order_acquire);
    if ((gen & 1U) != 0 || s->generation.load(std::memory_order_relaxed) != gen ||
        meta.seq != cur || meta.dims != dims) {
      sleepS(0.002);  // the slot was being rewritten or the executor moved on: look again
      continue;
    }
    const int64_t k = seg.telemetry()->current_step.load(std::memory_order_relaxed);
    std::fprintf(out,
                 "# driftctl dump-chunk %s: seq %" PRIu64 " epoch %" PRIu64
                 " slot %u generation "
                 "%" PRIu64 " start_step %" PRId64 " obs_step %" PRId64
                 " rows %u prefix_len %u exec_offset %u current_step %" PRId64 "\n",
                 seg.name().c_str(), meta.seq, meta.epoch, slot, gen, meta.start_step,
                 meta.obs_step, n_rows, meta.prefix_len, meta.exec_offset, k);
    std::fprintf(out, "# mask");
    for (uint32_t j = 0; j < dims; ++j)
      std::fprintf(out, "%s%u", j == 0 ? " " : ",", mask[j]);
    std::fprintf(out, "\nstep,row,committed,executing");
    for (uint32_t j = 0; j < dims; ++j)
      std::fprintf(out, ",%s", jointName(o, j).c_str());
    std::fprintf(out, "\n");
    for (uint32_t r = 0; r < n_rows; ++r) {
      const int64_t step = meta.start_step + r;
      std::fprintf(out, "%" PRId64 ",%u,%d,%d", step, r, r < meta.prefix_len ? 1 : 0,
                   step == k ? 1 : 0);
      for (uint32_t j = 0; j < dims; ++j)
        std::fprintf(out, ",%.9g", static_cast<double>(rows[static_cast<size_t>(r) * dims + j]));
      std::fprintf(out, "\n");
    }
    return 0;
  }
  std::fprintf(stderr, "driftctl: could not copy a consistent chunk (slot rewritten 200 times)\n");
  return 1;
}

int postMailbox(rt::ShmSegment& seg, rt::MailboxCommand cmd, const char* what,
                const CtlOptions& o) {
  rt::SegmentHeader* h = seg.header();
  if (!processAlive(h->owner_pid)) {
    std::fprintf(stderr, "driftctl: driftd (pid %u) of %s is not running\n", h->owner_pid,
                 seg.name().c_str());
    return 3;
  }
  const int64_t until = base::monotonicNs() + static_cast<int64_t>(o.timeout_s * 1e9);
  // One request at a time: take the mailbox by CAS'ing kNone -> cmd (acq_rel: pairs with the
  // daemon's release store of kNone after it handled the previous command).
  uint32_t expected = static_cast<uint32_t>(rt::MailboxCommand::kNone);
  while (!h->mailbox_cmd.compare_exchange_weak(expected, static_cast<uint32_t>(cmd),
                                               std::memory_order_acq_rel)) {
    expected = static_cast<uint32_t>(rt::MailboxCommand::kNone);
    if (base::monotonicNs() > until) {
      std::fprintf(stderr, "driftctl: %s: the mailbox stayed busy for %.1f s\n", what, o.timeout_s);
      return 4;
    }
    sleepS(0.005);
  }
  // release: the command above happens-before the daemon's acquire of the new seq.
  const uint64_t seq = h->mailbox_seq.fetch_add(1, std::memory_order_acq_rel) + 1;
  // acquire: pairs with the daemon's release of mailbox_ack after it handled the command.
  while (h->mailbox_ack.load(std::memory_order_acquire) < seq) {
    if (base::monotonicNs() > until) {
      std::fprintf(stderr, "driftctl: %s: driftd (pid %u) did not acknowledge within %.1f s\n",
                   what, h->owner_pid, o.timeout_s);
      return 4;
    }
    sleepS(0.002);
  }
  // acquire: pairs with the daemon's release store of the final result (a pending reset's).
  auto result = [h] { return h->mailbox_result.load(std::memory_order_acquire); };
  while (cmd == rt::MailboxCommand::kReset &&
         result() == static_cast<uint32_t>(rt::MailboxResult::kPending)) {
    if (base::monotonicNs() > until) {
      std::fprintf(stderr, "driftctl: reset: the HAL's recovery did not finish within %.1f s\n",
                   o.timeout_s);
      return 4;
    }
    sleepS(0.005);
  }
  if (cmd == rt::MailboxCommand::kReset &&
      result() == static_cast<uint32_t>(rt::MailboxResult::kRefused)) {
    std::fprintf(stderr,
                 "driftctl: reset refused by driftd: the HAL's fault persists (the driftd log's "
                 "\"reset refused:\" line names the motor and the cause); still in fault\n");
    return 5;
  }
  return 0;
}

int cmdMailbox(rt::ShmSegment& seg, rt::MailboxCommand cmd, const CtlOptions& o) {
  const char* what = cmd == rt::MailboxCommand::kEstop ? "estop" : "reset";
  const rt::TelemetrySnapshot before = rt::snapshotTelemetry(seg);
  const int64_t until = base::monotonicNs() + static_cast<int64_t>(o.timeout_s * 1e9);
  if (int rc = postMailbox(seg, cmd, what, o); rc != 0) return rc;
  // The daemon has validated it; wait for the executor to act (one tick) and report the effect.
  while (true) {
    const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg);
    if (cmd == rt::MailboxCommand::kEstop && s.lifecycle == rt::Lifecycle::kFault) {
      std::printf("e-stop latched: executor in fault (%s); `driftctl reset` clears it\n",
                  rt::toString(s.fault));
      return 0;
    }
    if (cmd == rt::MailboxCommand::kReset) {
      if (before.lifecycle != rt::Lifecycle::kFault) {
        std::fprintf(stderr,
                     "driftctl: reset refused by driftd: the executor is %s, not in fault\n",
                     rt::toString(before.lifecycle));
        return 5;
      }
      if (s.resets > before.resets && s.lifecycle == rt::Lifecycle::kActive) {
        std::printf("reset done: executor active again (reset #%" PRIu64 ", epoch %" PRIu64
                    "); it holds position until a new chunk arrives\n",
                    s.resets, s.current_epoch);
        return 0;
      }
    }
    if (base::monotonicNs() > until) {
      std::fprintf(stderr, "driftctl: %s acknowledged but the executor is %s (fault %s)\n", what,
                   rt::toString(s.lifecycle), rt::toString(s.fault));
      return 5;
    }
    sleepS(0.002);
  }
}

}  // namespace drift::daemon
