#include "hal/dds/dds_hal.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <system_error>

#include "base/clock.hpp"
#include "base/futex.hpp"
#include "hal/dds/dds_hal_counters.hpp"

namespace drift::hal {

namespace {

constexpr size_t kRttCapacity = 1U << 20;

}  // namespace

DdsHal::DdsHal(DdsHalConfig cfg, config::RobotConfig robot)
    : cfg_(std::move(cfg)),
      robot_(std::move(robot)),
      n_(static_cast<uint32_t>(robot_.joints.size())),
      ctr_(std::make_unique<Counters>()),
      timeout_ns_(static_cast<int64_t>(std::llround(cfg_.state_timeout_s * 1e9))) {}

DdsHal::~DdsHal() {
  stopThreads();
  writer_.reset();
  reader_.reset();
  monitor_.reset();
  participant_.reset();
}

std::string DdsHal::name() const {
  return std::string("dds/") + toString(cfg_.profile);
}

HalCapabilities DdsHal::capabilities() const {
  return {.damp =
              profile_ ? profile_->supportsDamp() : cfg_.profile != WireProfileKind::kRos2Control};
}

Result<void> DdsHal::configure() {
  if (participant_) return makeError("dds: configure() called twice");
  if (n_ == 0 || n_ > motorSlots(cfg_.profile)) return makeError("dds: joint count out of range");
  profile_ = makeWireProfile(cfg_, robot_);
  auto p = comms::dds::Participant::create(cfg_.participant, cfg_.threads.cyclone);
  if (!p) return makeError("dds: " + p.error());
  participant_ = std::move(p.value());
  auto ct = participant_->topic(profile_->commandType(), cfg_.command_topic);
  if (!ct) return makeError("dds: " + ct.error());
  command_topic_ = std::move(ct.value());
  auto st = participant_->topic(profile_->stateType(), cfg_.state_topic);
  if (!st) return makeError("dds: " + st.error());
  state_topic_ = std::move(st.value());
  auto w = participant_->writer(command_topic_, cfg_.command_qos);
  if (!w) return makeError("dds: command writer on '" + cfg_.command_topic + "': " + w.error());
  writer_ = std::move(w.value());
  // Samples are taken in a data-available listener, on the Cyclone thread that received them.
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &DdsHal::onDataAvailable);
  auto r = participant_->reader(state_topic_, cfg_.state_qos, l);
  dds_delete_listener(l);
  if (!r) return makeError("dds: state reader on '" + cfg_.state_topic + "': " + r.error());
  reader_ = std::move(r.value());
  // Best-effort monitor on our own command topic: it matches every writer there (ours
  // included), so more than one matched writer means somebody else commands the robot.
  dds_listener_t* ml = dds_create_listener(this);
  dds_lset_subscription_matched(ml, &DdsHal::onCommandTopicMatched);
  auto m = participant_->reader(command_topic_,
                                comms::dds::defaultQos(comms::dds::QosProfile::kCommand), ml);
  dds_delete_listener(ml);
  if (!m) return makeError("dds: command topic monitor: " + m.error());
  monitor_ = std::move(m.value());
  const size_t words = (profile_->stateType()->m_size + sizeof(uint64_t) - 1) / sizeof(uint64_t);
  rx_buf_.assign(words, 0);
  ring_ = std::make_unique<base::SpscRing<TxEntry>>(cfg_.command_ring);
  rtt_.reserve(cfg_.profile == WireProfileKind::kDriftNative ? kRttCapacity : 0);
  return {};
}

Result<void> DdsHal::activate() {
  if (!participant_) return makeError("dds: activate() before configure()");
  if (active_) return {};
  feedback_fault_.store(false, std::memory_order_relaxed);  // relaxed: no receiver runs yet
  plausible_since_ns_.store(0, std::memory_order_relaxed);  // relaxed: no receiver runs yet
  last_checked_ns_.store(0, std::memory_order_relaxed);
  recovery_done_.store(false, std::memory_order_relaxed);
  recovery_ = RecoveryStatus::kIdle;
  have_prev_q_ = false;
  // relaxed: the threads are started after this store (thread creation synchronises).
  running_.store(true, std::memory_order_relaxed);
  logger_running_.store(true, std::memory_order_relaxed);
  logger_ = std::thread([this] { loggerLoop(); });
  if (!cfg_.write_from_rt) tx_thread_ = std::thread([this] { sendLoop(); });
  // release: the receive-thread state reset above is visible to the next listener callback.
  receiving_.store(true, std::memory_order_release);
  // The matched status may have changed before the listener was ours to act on.
  dds_subscription_matched_status_t ms{};
  if (dds_get_subscription_matched_status(monitor_.get(), &ms) == DDS_RETCODE_OK) {
    setCommandWriters(ms.current_count);
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(cfg_.activate_timeout_s);
  auto fail = [this](const std::string& msg) -> Result<void> {
    stopThreads();
    return makeError(msg);
  };
  while (board_.version() == 0 || feedback_fault_.load(std::memory_order_acquire)) {
    // acquire: pairs with the receive path's release store; fault_event_ is complete.
    if (feedback_fault_.load(std::memory_order_acquire)) {
      return fail("dds: refusing activation: " + describe(fault_event_) +
                  " (no command has been sent)");
    }
    if (ctr_->bad_names.load(std::memory_order_relaxed) > 0) {  // relaxed: statistic
      return fail("dds: " + cfg_.state_topic + ": " + profile_->mappingError());
    }
    if (std::chrono::steady_clock::now() > deadline) {
      const DdsHalCounters c = counters();
      std::string msg = "dds: no valid state on '" + cfg_.state_topic + "' within " +
                        std::to_string(cfg_.activate_timeout_s) + " s: ";
      if (c.samples_received == 0) {
        msg += "nothing received: is the robot (or drift-ddspeer) publishing on domain " +
               std::to_string(cfg_.participant.domain_id) + "?";
      } else {
        // Samples arrive but every one was refused: the robot is there, its data is not usable.
        msg += std::to_string(c.samples_received) + " samples received, all dropped (bad_crc " +
               std::to_string(c.bad_crc) + ", bad_header " + std::to_string(c.bad_header) +
               ", wrong_size " + std::to_string(c.wrong_size) + ", nan " + std::to_string(c.nan) +
               "; see the log lines above for the joint and field)";
      }
      return fail(msg);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  last_version_ = 0;
  last_fresh_ns_ = base::monotonicNs();
  stale_ = false;
  guard_ = true;
  {
    RxEntry first;
    uint64_t v = 0;
    seen_writer_epoch_ = board_.readFromRT(first, v) ? first.writer_epoch : 0;
  }
  active_ = true;
  const DdsHalCounters c = counters();
  if (c.receive_sched_error != 0 || c.send_sched_error != 0) {
    const int err = c.receive_sched_error != 0 ? c.receive_sched_error : c.send_sched_error;
    std::fprintf(stderr,
                 "dds: warning: cannot give the DDS %s thread SCHED_FIFO priority %d%s: %s; it "
                 "runs with normal scheduling (hal.dds.threads)\n",
                 c.receive_sched_error != 0 ? "receive" : "send", cfg_.threads.priority,
                 cfg_.threads.cpus.empty() ? "" : " / its CPUs",
                 std::error_code(err, std::generic_category()).message().c_str());
  }
  return {};
}

Result<void> DdsHal::deactivate() {
  const bool was_active = active_;
  active_ = false;
  stopThreads();
  if (was_active) std::fprintf(stderr, "%s\n", summary().c_str());
  return {};
}

std::string DdsHal::summary() const {
  const DdsHalCounters c = counters();
  std::string s = "dds hal (" + std::string(toString(cfg_.profile)) + "):";
  auto add = [&s](const char* k, auto v) { s += std::string(" ") + k + "=" + std::to_string(v); };
  add("commands_pushed", c.commands_pushed);
  add("commands_written", c.commands_written);
  add("commands_coalesced", c.commands_coalesced);
  add("ring_full_drops", c.ring_full_drops);
  add("write_errors", c.write_errors);
  add("samples_received", c.samples_received);
  add("samples_accepted", c.samples_accepted);
  add("bad_crc", c.bad_crc);
  add("bad_header", c.bad_header);
  add("wrong_size", c.wrong_size);
  add("nan", c.nan);
  add("bad_names", c.bad_names);
  add("out_of_order", c.out_of_order);
  add("clock_jumps", c.clock_jumps);
  add("writer_changes", c.writer_changes);
  add("foreign_writer_events", c.foreign_writer_events);
  add("stale_events", c.stale_events);
  add("recoveries", c.recoveries);
  add("first_stale_age_us", c.first_stale_age_ns / 1000);
  add("nan_ignored", c.nan_ignored);
  add("implausible", c.implausible);
  add("plausibility_faults", c.plausibility_faults);
  add("extra_joints", c.extra_joints);
  add("commands_withheld", c.commands_withheld);
  add("state_timeout_us", timeout_ns_ / 1000);
  return s;
}

void DdsHal::stopThreads() {
  // release: pairs with the listener's acquire load. Then swap the listener out: Cyclone waits
  // for a callback in progress, so none runs (or touches rx_buf_) after this.
  receiving_.store(false, std::memory_order_release);
  if (reader_.valid()) {
    dds_listener_t* l = dds_create_listener(this);
    dds_set_listener(reader_.get(), l);
    dds_delete_listener(l);
    if (cfg_.profile == WireProfileKind::kRos2Control && !rx_buf_.empty()) {
      dds_sample_free(rx_buf_.data(), profile_->stateType(), DDS_FREE_CONTENTS);
    }
    std::fill(rx_buf_.begin(), rx_buf_.end(), 0);
    dds_listener_t* again = dds_create_listener(this);
    dds_lset_data_available(again, &DdsHal::onDataAvailable);
    dds_set_listener(reader_.get(), again);
    dds_delete_listener(again);
  }
  // release: pairs with the send loop's acquire load; it exits at its next check.
  running_.store(false, std::memory_order_release);
  // seq_cst: see tx_wake_; then an unconditional wake-up out of its futex wait.
  tx_wake_.fetch_add(1, std::memory_order_seq_cst);
  base::futexWake(tx_wake_, 1);
  if (tx_thread_.joinable()) tx_thread_.join();
  logger_running_.store(false, std::memory_order_relaxed);  // relaxed: join() orders the rest
  if (logger_.joinable()) logger_.join();
  flushLog();
}

// RT-safe
HalStatus DdsHal::read(RobotState& state) noexcept {
  const int64_t now = base::monotonicNs();
  RxEntry e;
  uint64_t version = 0;
  bool fresh = false;
  bool restarted = false;
  if (board_.readFromRT(e, version) && version != last_version_) {
    last_version_ = version;
    if (now - e.state.stamp_ns <= timeout_ns_) {
      state = e.state;
      last_fresh_ns_ = e.state.stamp_ns;
      fresh = true;
      restarted = e.writer_epoch != seen_writer_epoch_ && active_;
      seen_writer_epoch_ = e.writer_epoch;
      for (uint32_t i = 0; i < n_; ++i) {
        const auto& j = robot_.joints[i];
        measured_[i] = std::clamp(e.state.position[i], j.position_min, j.position_max);
      }
    }
  }
  HalStatus status = HalStatus::kNoData;
  if (fresh) {
    status = e.fault != 0 ? HalStatus::kFault : HalStatus::kOk;
  } else if (now - last_fresh_ns_ > timeout_ns_) {
    status = HalStatus::kStale;
  }
  const int64_t age = now - last_fresh_ns_;
  if (restarted) {
    // A robot restarted faster than state_timeout: as good as stale (it may stand anywhere);
    // the executor takes its safe state and re-seeds its hold pose from the next state.
    status = HalStatus::kStale;
    rtEvent({.kind = DdsEventKind::kRestart,
             .count = ctr_->writer_changes.load(std::memory_order_relaxed)});  // statistic
  }
  if (status == HalStatus::kStale && !stale_) {
    stale_ = true;
    if (ctr_->first_stale_age_ns.load(std::memory_order_relaxed) == 0) {  // relaxed: statistic
      ctr_->first_stale_age_ns.store(age, std::memory_order_relaxed);
    }
    const uint64_t n = ctr_->stale_events.fetch_add(1, std::memory_order_relaxed) + 1;  // stat
    if (!restarted) {
      rtEvent({.kind = DdsEventKind::kStale, .value = static_cast<double>(age) * 1e-9, .count = n});
    }
  } else if (fresh && stale_ && !restarted) {
    stale_ = false;
    guard_ = true;
    const uint64_t n = ctr_->recoveries.fetch_add(1, std::memory_order_relaxed) + 1;  // stat
    rtEvent({.kind = DdsEventKind::kRecovery, .count = n});
  }
  // acquire: pairs with the receive path's release store (a latched feedback fault).
  if (feedback_fault_.load(std::memory_order_acquire) && status != HalStatus::kStale) {
    status = HalStatus::kFault;
  }
  // relaxed: stand-alone flag, see Counters.
  if (cfg_.foreign_command_writer == ForeignWriterPolicy::kFault &&
      ctr_->foreign_present.load(std::memory_order_relaxed) && status != HalStatus::kStale) {
    status = HalStatus::kFault;
  }
  return status;
}

// RT-safe
HalStatus DdsHal::write(const Command& cmd) noexcept {
  if (!active_ || cmd.joints != n_) return HalStatus::kError;
  if (stale_) {
    // Nobody to deliver to, or a robot whose position is unknown: a command now could only be
    // a step once it is back. Withheld (counted); the robot's own watchdog sees silence.
    ctr_->commands_withheld.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    return HalStatus::kOk;
  }
  if (guard_ && cmd.mode == CommandMode::kPosition) {
    // The first position command after activation or a recovery must start where the robot is.
    for (uint32_t i = 0; i < n_; ++i) {
      const double d = std::abs(cmd.position[i] - measured_[i]);
      if (!(d <= cfg_.feedback.command_bound)) {
        ctr_->commands_withheld.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
        if (logOccurrence(++withheld_events_)) {
          rtEvent({.kind = DdsEventKind::kWithheld,
                   .joint = i,
                   .value = cmd.position[i] - measured_[i],
                   .bound = cfg_.feedback.command_bound,
                   .count = withheld_events_});
        }
        return HalStatus::kError;
      }
    }
  }
  guard_ = false;
  if (cfg_.write_from_rt) return writeNow(cmd);
  TxEntry e;
  e.cmd = cmd;
  e.seq = ++tx_seq_;
  e.stamp_ns = base::monotonicNs();
  if (!ring_->tryPush(e)) {
    ctr_->ring_full_drops.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    return HalStatus::kError;
  }
  ctr_->commands_pushed.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  // seq_cst: see tx_wake_ (a store-load pair with the send thread's tx_waiting_); a
  // non-blocking FUTEX_WAKE only while the send thread sleeps.
  tx_wake_.fetch_add(1, std::memory_order_seq_cst);
  if (tx_waiting_.load(std::memory_order_seq_cst)) {
    base::futexWake(tx_wake_, 1);
  }
  return HalStatus::kOk;
}

// RT-safe only in the sense of hal.dds.write_from_rt (docs/dds.md): no lock or allocation of
// ours, but dds_write allocates a serialised sample, takes the writer's lock and calls sendmsg.
HalStatus DdsHal::writeNow(const Command& cmd) noexcept {
  const CommandMeta meta{++tx_seq_, base::monotonicNs()};
  ctr_->commands_pushed.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  if (dds_write(writer_.get(), profile_->encodeCommand(cmd, meta)) != DDS_RETCODE_OK) {
    ctr_->write_errors.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    return HalStatus::kError;
  }
  ctr_->commands_written.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  return HalStatus::kOk;
}

void DdsHal::sendLoop() {
  pthread_setname_np(pthread_self(), "drift-dds-tx");
  applySchedToThisThread(tx_sched_);
  auto latest = std::make_unique<TxEntry>();
  auto tmp = std::make_unique<TxEntry>();
  for (;;) {
    // acquire: pairs with write()'s release increment (ring slots visible).
    const uint32_t seen = tx_wake_.load(std::memory_order_acquire);
    // acquire: pairs with stopThreads()' release store.
    if (!running_.load(std::memory_order_acquire)) return;
    bool any = false;
    while (ring_->tryPop(*tmp)) {
      if (any) ctr_->commands_coalesced.fetch_add(1, std::memory_order_relaxed);  // statistic
      std::swap(latest, tmp);
      any = true;
    }
    if (!any) {
      // seq_cst: see tx_wake_. Sleeps at once (no spinning, no sched_yield: base/futex.hpp).
      tx_waiting_.store(true, std::memory_order_seq_cst);
      if (tx_wake_.load(std::memory_order_seq_cst) == seen) {
        base::futexWait(tx_wake_, seen);
      }
      tx_waiting_.store(false, std::memory_order_relaxed);  // relaxed: only skips a wake-up
      continue;
    }
    const void* sample =
        profile_->encodeCommand(latest->cmd, CommandMeta{latest->seq, latest->stamp_ns});
    if (dds_write(writer_.get(), sample) == DDS_RETCODE_OK) {
      ctr_->commands_written.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    } else {
      ctr_->write_errors.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    }
  }
}

void DdsHal::describeCounters(HalCounterList& out) const {
  const Counters& c = *ctr_;
  out.add("dds.commands_pushed", c.commands_pushed, HalCounterKind::kTraffic);
  out.add("dds.ring_full_drops", c.ring_full_drops);
  out.add("dds.stale_events", c.stale_events);
  // Recoveries are logged by the HAL itself (not kRecovery, which would log them twice).
  out.add("dds.recoveries", c.recoveries, HalCounterKind::kTraffic);
  out.add("dds.first_stale_age_ns", c.first_stale_age_ns, HalCounterKind::kGauge);
  out.add("dds.commands_written", c.commands_written, HalCounterKind::kTraffic);
  out.add("dds.commands_coalesced", c.commands_coalesced, HalCounterKind::kTraffic);
  out.add("dds.write_errors", c.write_errors);
  out.add("dds.samples_received", c.received, HalCounterKind::kTraffic);
  out.add("dds.samples_accepted", c.accepted, HalCounterKind::kTraffic);
  out.add("dds.bad_crc", c.bad_crc);
  out.add("dds.bad_header", c.bad_header);
  out.add("dds.wrong_size", c.wrong_size);
  out.add("dds.nan", c.nan);
  out.add("dds.bad_names", c.bad_names);
  out.add("dds.out_of_order", c.out_of_order);
  out.add("dds.clock_jumps", c.clock_jumps);
  out.add("dds.writer_changes", c.writer_changes);
  out.add("dds.foreign_writer_events", c.foreign_events);
  out.add("dds.command_topic_writers", c.command_writers, HalCounterKind::kGauge);
  out.add("dds.last_round_trip_ns", c.last_rtt_ns, HalCounterKind::kGauge);
  out.add("dds.round_trips", c.round_trips, HalCounterKind::kTraffic);
  out.add("dds.foreign_writer_present", c.foreign_present, HalCounterKind::kGauge);
  out.add("dds.nan_ignored", c.nan_ignored, HalCounterKind::kTraffic);  // unused interfaces
  out.add("dds.implausible", c.implausible);
  out.add("dds.plausibility_faults", c.plausibility_faults);
  out.add("dds.extra_joints", c.extra_joints, HalCounterKind::kGauge);
  out.add("dds.commands_withheld", c.commands_withheld);
}

DdsHalCounters DdsHal::counters() const {
  const auto& c = *ctr_;
  constexpr auto r = std::memory_order_relaxed;  // relaxed: statistics snapshot
  DdsHalCounters o;
  o.commands_pushed = c.commands_pushed.load(r);
  o.ring_full_drops = c.ring_full_drops.load(r);
  o.stale_events = c.stale_events.load(r);
  o.recoveries = c.recoveries.load(r);
  o.commands_written = c.commands_written.load(r);
  o.commands_coalesced = c.commands_coalesced.load(r);
  o.write_errors = c.write_errors.load(r);
  o.samples_received = c.received.load(r);
  o.samples_accepted = c.accepted.load(r);
  o.bad_crc = c.bad_crc.load(r);
  o.bad_header = c.bad_header.load(r);
  o.wrong_size = c.wrong_size.load(r);
  o.nan = c.nan.load(r);
  o.bad_names = c.bad_names.load(r);
  o.out_of_order = c.out_of_order.load(r);
  o.clock_jumps = c.clock_jumps.load(r);
  o.writer_changes = c.writer_changes.load(r);
  o.foreign_writer_events = c.foreign_events.load(r);
  o.command_topic_writers = c.command_writers.load(r);
  o.last_round_trip_ns = c.last_rtt_ns.load(r);
  o.round_trips = c.round_trips.load(r);
  o.first_stale_age_ns = c.first_stale_age_ns.load(r);
  o.nan_ignored = c.nan_ignored.load(r);
  o.implausible = c.implausible.load(r);
  o.plausibility_faults = c.plausibility_faults.load(r);
  o.extra_joints = c.extra_joints.load(r);
  o.commands_withheld = c.commands_withheld.load(r);
  o.send_sched_error = std::max(0, tx_sched_.load(r));
  o.receive_sched_error = std::max(0, rx_sched_.load(r));
  return o;
}

}  // namespace drift::hal
