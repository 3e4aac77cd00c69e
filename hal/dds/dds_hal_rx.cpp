// DdsHal's receive path (Cyclone listener callbacks: validation and feedback plausibility), the
// scheduling of its DDS threads, and its logger thread.

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "base/clock.hpp"
#include "base/futex.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/dds/dds_hal_counters.hpp"

namespace drift::hal {

const char* toString(DdsInterface i) {
  switch (i) {
    case DdsInterface::kPosition:
      return "position";
    case DdsInterface::kVelocity:
      return "velocity";
    case DdsInterface::kEffort:
      return "effort";
  }
  return "?";
}

namespace {

// "%+.3f" (signed) or "%.3f" / "%.0f".
std::string num(double v, bool plus, bool integral = false) {
  char b[64];
  if (integral) {
    std::snprintf(b, sizeof b, "%.0f", v);
  } else if (plus) {
    std::snprintf(b, sizeof b, "%+.3f", v);
  } else {
    std::snprintf(b, sizeof b, "%.3f", v);
  }
  return b;
}

// Cyclone names the threads that receive from its sockets "recv", "recvUC", "recvMC", and its
// delivery queues "dq.*". Samples written in this process are delivered on the writer's own
// thread, which is not ours to reschedule.
bool isCycloneDeliveryThread() {
  char name[32] = {};
  if (pthread_getname_np(pthread_self(), name, sizeof name) != 0) return false;
  return std::strncmp(name, "recv", 4) == 0 || std::strncmp(name, "dq.", 3) == 0;
}

}  // namespace

void DdsHal::applySchedToThisThread(std::atomic<int>& result) const {
  int err = 0;
  if (cfg_.threads.priority > 0) {
    sched_param sp{};
    sp.sched_priority = cfg_.threads.priority;
    err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  }
  if (err == 0 && !cfg_.threads.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cfg_.threads.cpus)
      CPU_SET(c, &set);
    err = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  }
  result.store(err, std::memory_order_relaxed);  // relaxed: a report read by activate()
}

void DdsHal::onDataAvailable(dds_entity_t, void* arg) {
  auto* self = static_cast<DdsHal*>(arg);
  // acquire: pairs with activate()'s release store (receive state reset before it).
  if (!self->receiving_.load(std::memory_order_acquire)) return;
  thread_local bool scheduled = false;
  if (!scheduled && isCycloneDeliveryThread()) {
    scheduled = true;
    self->applySchedToThisThread(self->rx_sched_);
  }
  self->takeStates();
}

void DdsHal::wakeRoundTripWaiters() {
  // seq_cst: see echo_word_ (a store-load pair with waitForRoundTrip()).
  echo_word_.fetch_add(1, std::memory_order_seq_cst);
  if (echo_waiters_.load(std::memory_order_seq_cst) != 0) {
    base::futexWake(echo_word_, INT32_MAX);
  }
}

bool DdsHal::waitForRoundTrip(uint64_t seen, int64_t timeout_ns) const {
  const int64_t deadline = base::monotonicNs() + timeout_ns;
  echo_waiters_.fetch_add(1, std::memory_order_seq_cst);  // seq_cst: see echo_word_
  bool done = false;
  for (;;) {
    const uint32_t word = echo_word_.load(std::memory_order_seq_cst);  // seq_cst: see echo_word_
    // relaxed: a statistic, incremented before the word; the word's seq_cst orders the two.
    if (ctr_->round_trips.load(std::memory_order_relaxed) > seen) {
      done = true;
      break;
    }
    const int64_t left = deadline - base::monotonicNs();
    if (left <= 0) {
      break;
    }
    const timespec ts = base::toTimespec(left);
    base::futexWait(echo_word_, word, &ts);
  }
  echo_waiters_.fetch_sub(1, std::memory_order_seq_cst);  // seq_cst: see echo_word_
  return done;
}

void DdsHal::onCommandTopicMatched(dds_entity_t, const dds_subscription_matched_status_t status,
                                   void* arg) {
  static_cast<DdsHal*>(arg)->setCommandWriters(status.current_count);
}

void DdsHal::setCommandWriters(uint32_t current) {
  auto& c = *ctr_;
  c.command_writers.store(current, std::memory_order_relaxed);  // relaxed: statistic
  const bool foreign = current > 1;
  // relaxed: see Counters (a stand-alone flag); the exchange makes the event count once.
  if (foreign && !c.foreign_present.exchange(true, std::memory_order_relaxed)) {
    c.foreign_events.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  }
  if (!foreign) c.foreign_present.store(false, std::memory_order_relaxed);  // relaxed: flag
}

void DdsHal::takeStates() {
  const bool flat = cfg_.profile != WireProfileKind::kRos2Control;  // no sequences or strings
  for (;;) {
    // Flat (pointer-free) types are zeroed before each take so that struct padding is zero
    // for the CRC; types with sequences keep their buffers between takes.
    if (flat) std::memset(rx_buf_.data(), 0, rx_buf_.size() * sizeof(uint64_t));
    void* samples[1] = {rx_buf_.data()};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(reader_.get(), samples, &info, 1, 1);
    if (n <= 0) return;
    if (!info.valid_data) continue;
    handleState(rx_buf_.data(), info, base::monotonicNs());
  }
}

void DdsHal::handleState(const void* sample, const dds_sample_info_t& info, int64_t now) {
  auto& c = *ctr_;
  c.received.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  RxEntry e{};
  StateMeta meta;
  switch (profile_->decodeState(sample, e.state, meta)) {
    case Verdict::kOk:
      break;
    case Verdict::kBadCrc:
      c.bad_crc.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      dropped(Verdict::kBadCrc);
      return;
    case Verdict::kBadHeader:
      c.bad_header.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      dropped(Verdict::kBadHeader);
      return;
    case Verdict::kWrongSize:
      c.wrong_size.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      dropped(Verdict::kWrongSize);
      return;
    case Verdict::kNan:
      c.nan.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      dropped(Verdict::kNan);
      return;
    case Verdict::kBadNames:
      c.bad_names.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      dropped(Verdict::kBadNames);
      return;
  }
  if (const uint32_t extra = profile_->extraJoints(); extra != 0) {
    c.extra_joints.store(extra, std::memory_order_relaxed);  // relaxed: statistic
    if (!extra_logged_) {
      extra_logged_ = true;
      rxEvent({.kind = DdsEventKind::kExtraJoints, .count = extra});
    }
  }
  if (info.publication_handle != last_writer_) {
    // A new robot process (or a restarted one): its sequence, clock and pose start afresh.
    if (last_writer_ != 0) {
      c.writer_changes.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      ++writer_epoch_;
    }
    last_writer_ = info.publication_handle;
    have_seq_ = false;
    have_stamp_ = false;
    have_prev_q_ = false;
  }
  if (meta.has_seq) {
    if (have_seq_ && meta.seq <= last_seq_) {
      c.out_of_order.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      return;
    }
    have_seq_ = true;
    last_seq_ = meta.seq;
  }
  last_checked_ns_.store(now, std::memory_order_relaxed);  // relaxed: stand-alone time
  if (!checkFeedback(e.state, now)) {
    plausible_since_ns_.store(0, std::memory_order_relaxed);  // relaxed: stand-alone time
    return;
  }
  if (plausible_since_ns_.load(std::memory_order_relaxed) == 0) {  // relaxed: own variable
    plausible_since_ns_.store(now, std::memory_order_relaxed);
  }
  if (meta.has_stamp) {
    // The source clock must advance like ours between two samples; a step either way is a
    // clock jump. Counted only: staleness is judged on our own reception clock.
    if (have_stamp_) {
      const int64_t dsrc = meta.source_stamp_ns - last_src_ns_;
      const int64_t dloc = now - last_local_ns_;
      if (dsrc < 0 || std::llabs(dsrc - dloc) > static_cast<int64_t>(cfg_.max_clock_jump_s * 1e9)) {
        c.clock_jumps.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      }
    }
    have_stamp_ = true;
    last_src_ns_ = meta.source_stamp_ns;
    last_local_ns_ = now;
  }
  if (meta.command_stamp_ns > 0 && meta.command_seq != last_echo_seq_) {
    last_echo_seq_ = meta.command_seq;
    const int64_t rtt = now - meta.command_stamp_ns;
    c.last_rtt_ns.store(rtt, std::memory_order_relaxed);    // relaxed: statistic
    c.round_trips.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    if (rtt_.size() < rtt_.capacity()) rtt_.push_back(rtt);
    wakeRoundTripWaiters();
  }
  // After a plausibility fault only plausible samples still reach the board: read() reports
  // kFault whatever they say, and a reset (recoveryStatus) then holds where the robot is.
  e.state.stamp_ns = now;
  e.fault = meta.fault;
  e.writer_epoch = writer_epoch_;
  board_.writeFromNonRT(e);
  c.accepted.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
}

bool DdsHal::checkFeedback(RobotState& s, int64_t now) {
  auto& c = *ctr_;
  const config::DdsFeedbackLimits& fb = cfg_.feedback;
  const bool used[3] = {true, cfg_.interfaces.velocity, cfg_.interfaces.effort};
  bool ignored = false;
  for (uint32_t i = 0; i < n_; ++i) {
    double* v[3] = {&s.position[i], &s.velocity[i], &s.effort[i]};
    for (uint8_t k = 0; k < 3; ++k) {
      if (std::isfinite(*v[k])) continue;
      if (!used[k]) {
        *v[k] = 0.0;  // an interface the robot does not have (joint_state_broadcaster's NaN)
        ignored = true;
        continue;
      }
      c.nan.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      refuseFeedback(DdsEventKind::kNonFinite, i, k, *v[k], 0.0, now);
      return false;
    }
  }
  if (ignored) c.nan_ignored.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  for (uint32_t i = 0; i < n_; ++i) {
    const config::JointConfig& j = robot_.joints[i];
    const double q = s.position[i];
    const double v_bound = fb.velocity_factor * j.velocity_max;
    if (q < j.position_min - fb.position_margin || q > j.position_max + fb.position_margin) {
      refuseFeedback(DdsEventKind::kPosition, i, 0, q, fb.position_margin, now);
      return false;
    }
    if (used[1] && std::abs(s.velocity[i]) > v_bound) {
      refuseFeedback(DdsEventKind::kVelocity, i, 1, s.velocity[i], v_bound, now);
      return false;
    }
    if (have_prev_q_) {
      const double dt = static_cast<double>(now - prev_q_ns_) * 1e-9;
      const double allowed = v_bound * dt + fb.position_margin;
      if (std::abs(q - prev_q_[i]) > allowed) {
        refuseFeedback(DdsEventKind::kJump, i, 0, q - prev_q_[i], allowed, now);
        return false;
      }
    }
  }
  // Only a plausible sample moves the jump reference (a refused one explains nothing).
  std::copy_n(s.position.begin(), n_, prev_q_.begin());
  prev_q_ns_ = now;
  have_prev_q_ = true;
  return true;
}

void DdsHal::refuseFeedback(DdsEventKind kind, uint32_t joint, uint8_t iface, double value,
                            double bound, int64_t) {
  auto& c = *ctr_;
  const bool nan = kind == DdsEventKind::kNonFinite;
  if (!nan) c.implausible.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  const DdsEvent e{.kind = kind, .iface = iface, .joint = joint, .value = value, .bound = bound};
  refusal_.writeFromNonRT(e);
  // acquire: pairs with the release store below (the same thread in practice).
  if (!feedback_fault_.load(std::memory_order_acquire)) {
    fault_event_ = e;
    c.plausibility_faults.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    // release: fault_event_ is complete before activate() / read() see the flag.
    feedback_fault_.store(true, std::memory_order_release);
  }
  uint64_t& n = nan ? nan_events_ : implausible_events_;
  uint64_t& logged = nan ? nan_logged_ : implausible_logged_;
  if (!logOccurrence(++n)) return;
  DdsEvent l = e;
  l.count = n;
  l.suppressed = n - logged - 1;
  logged = n;
  rxEvent(l);
}

void DdsHal::dropped(Verdict v) {
  const auto k = static_cast<size_t>(v);
  const uint64_t n = ++dropped_events_[k];
  if (!logOccurrence(n)) return;
  rxEvent({.kind = DdsEventKind::kDropped,
           .iface = static_cast<uint8_t>(v),
           .count = n,
           .suppressed = n - dropped_logged_[k] - 1});
  dropped_logged_[k] = n;
}

void DdsHal::rxEvent(const DdsEvent& e) {
  (void)rx_events_.tryPush(e);  // a full ring loses the line, never blocks the receive path
}

// RT-safe
void DdsHal::rtEvent(const DdsEvent& e) noexcept {
  (void)rt_events_.tryPush(e);  // a full ring loses the line, never blocks the RT thread
}

std::string DdsHal::describe(const DdsEvent& e) const {
  const std::string joint =
      e.joint < n_ ? "joint '" + robot_.joints[e.joint].name + "'" : std::string("a joint");
  switch (e.kind) {
    case DdsEventKind::kNonFinite:
      return joint + " reported a non-finite " + toString(static_cast<DdsInterface>(e.iface)) +
             " (" + num(e.value, false) + "), an interface drift uses (hal.dds.state_interfaces)";
    case DdsEventKind::kPosition: {
      const auto& j = robot_.joints[e.joint];
      return joint + " reported position " + num(e.value, true) + " rad, outside [" +
             num(j.position_min, true) + ", " + num(j.position_max, true) + "] by more than " +
             num(e.bound, false) + " rad (feedback.position_margin)";
    }
    case DdsEventKind::kVelocity:
      return joint + " reported velocity " + num(e.value, true) + " rad/s, beyond " +
             num(e.bound, false) + " rad/s (feedback.velocity_factor x velocity_limit)";
    case DdsEventKind::kJump:
      return joint + " position jumped by " + num(e.value, true) +
             " rad between two samples; the velocity bound explains at most " +
             num(e.bound, false) + " rad";
    case DdsEventKind::kExtraJoints:
      return "'" + cfg_.state_topic + "' names joints the robot config does not have; ignored: " +
             profile_->extraJointNames();
    case DdsEventKind::kStale:
      return "no fresh state on '" + cfg_.state_topic + "' for " + num(e.value * 1e3, false, true) +
             " ms (state_timeout_ms " + num(cfg_.state_timeout_s * 1e3, false, true) +
             "): robot stale, commands withheld until it is back";
    case DdsEventKind::kRecovery:
      return "state on '" + cfg_.state_topic + "' is back (recovery " + std::to_string(e.count) +
             "): the hold pose is re-seeded from the measured state; motion resumes on "
             "`driftctl reset`";
    case DdsEventKind::kRestart:
      return "state on '" + cfg_.state_topic + "' comes from a new writer (writer change " +
             std::to_string(e.count) +
             ": a restarted robot): treated as stale, the hold pose is re-seeded from its "
             "measured state";
    case DdsEventKind::kWithheld:
      return "command withheld: " + joint + " would step " + num(e.value, true) +
             " rad from its measured position (feedback.command_bound " + num(e.bound, false) +
             " rad)";
    case DdsEventKind::kDropped: {
      const auto v = static_cast<Verdict>(e.iface);
      std::string why = toString(v);
      if (v == Verdict::kBadNames) why += " (" + profile_->mappingError() + ")";
      return "dropped a state sample on '" + cfg_.state_topic + "': " + why;
    }
  }
  return "?";
}

void DdsHal::flushLog() {
  std::lock_guard lock(log_mu_);
  DdsEvent e;
  auto emit = [this](const DdsEvent& ev) {
    std::string line = "dds: ";
    const bool per_sample = ev.kind == DdsEventKind::kNonFinite ||
                            ev.kind == DdsEventKind::kPosition ||
                            ev.kind == DdsEventKind::kVelocity || ev.kind == DdsEventKind::kJump ||
                            ev.kind == DdsEventKind::kWithheld || ev.kind == DdsEventKind::kDropped;
    const bool feedback =
        per_sample && ev.kind != DdsEventKind::kWithheld && ev.kind != DdsEventKind::kDropped;
    if (feedback && ev.count == 1) {
      line += "FAULT implausible feedback: ";
    } else if (feedback) {
      line += "refused state: ";
    }
    line += describe(ev);
    if (per_sample) {
      line += "; " + std::to_string(ev.count) + " so far, " + std::to_string(ev.suppressed) +
              " not logged since the last line (logged at 1, 2, 4, 8, ...)";
    }
    std::fprintf(stderr, "%s\n", line.c_str());
  };
  while (rx_events_.tryPop(e))
    emit(e);
  while (rt_events_.tryPop(e))
    emit(e);
}

void DdsHal::loggerLoop() {
  pthread_setname_np(pthread_self(), "drift-dds-log");
  // relaxed: stop flag; join() in stopThreads() orders the rest.
  while (logger_running_.load(std::memory_order_relaxed)) {
    flushLog();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool DdsHal::requestRecovery() {
  // acquire: pairs with the receive path's release store of a latched plausibility fault.
  if (!feedback_fault_.load(std::memory_order_acquire)) return false;
  recovery_req_ns_ = base::monotonicNs();
  recovery_ = RecoveryStatus::kRunning;
  return true;
}

RecoveryStatus DdsHal::recoveryStatus(std::string* reason) {
  if (recovery_ != RecoveryStatus::kRunning) return recovery_;
  const int64_t now = base::monotonicNs();
  const auto window = static_cast<int64_t>(cfg_.feedback.recovery_s * 1e9);
  // A whole window after the request: samples sent before it count too, but a robot that
  // turns implausible again right after the request is still seen.
  if (now - recovery_req_ns_ < window) return RecoveryStatus::kRunning;
  const int64_t since = plausible_since_ns_.load(std::memory_order_relaxed);  // stand-alone
  const int64_t last = last_checked_ns_.load(std::memory_order_relaxed);      // stand-alone
  const auto timeout = static_cast<int64_t>(cfg_.state_timeout_s * 1e9);
  std::string why;
  if (last == 0 || now - last > timeout) {
    why = "no state from the robot within state_timeout_ms";
  } else if (since == 0) {
    DdsEvent ev{};
    uint64_t version = 0;
    why = "its feedback is still implausible: ";
    why += refusal_.readFromRT(ev, version) ? describe(ev) : std::string("(unknown)");
  } else if (now - since < window) {
    why = "its feedback has been plausible for " + std::to_string((now - since) / 1'000'000) +
          " ms only";
  }
  if (!why.empty()) {
    recovery_ = RecoveryStatus::kRefused;
    if (reason != nullptr) {
      *reason = "hal.dds: the robot did not recover: " + why + " (hal.dds.feedback.recovery_ms " +
                std::to_string(static_cast<int>(cfg_.feedback.recovery_s * 1e3)) +
                " ms of plausible samples needed)";
    }
    return recovery_;
  }
  // release: the RT thread's exchange sees the decision (nothing else is published with it).
  recovery_done_.store(true, std::memory_order_release);
  recovery_ = RecoveryStatus::kDone;
  return recovery_;
}

void DdsHal::clearFaultFromRT() noexcept {  // RT-safe
  // acq_rel: pairs with the owner's release store of an accepted recovery.
  if (!recovery_done_.exchange(false, std::memory_order_acq_rel)) return;
  // release: the receive path may latch a new fault from the next implausible sample on.
  feedback_fault_.store(false, std::memory_order_release);
  guard_ = true;  // the first position command must lie within feedback.command_bound
}

}  // namespace drift::hal
