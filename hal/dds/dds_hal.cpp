#include "hal/dds/dds_hal.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "base/clock.hpp"

namespace drift::hal {

namespace {

bool finiteState(const RobotState& s) noexcept {
  for (uint32_t i = 0; i < s.joints; ++i) {
    if (!std::isfinite(s.position[i]) || !std::isfinite(s.velocity[i]) ||
        !std::isfinite(s.effort[i])) {
      return false;
    }
  }
  return true;
}

constexpr size_t kRttCapacity = 1U << 20;

}  // namespace

// Statistics counters. Every one is written by exactly one thread (named on its group) and
// read by the owner; relaxed throughout: they are statistics and order no other memory.
struct DdsHal::Counters {
  // RT thread.
  std::atomic<uint64_t> commands_pushed{0};    // relaxed: statistic
  std::atomic<uint64_t> ring_full_drops{0};    // relaxed: statistic
  std::atomic<uint64_t> stale_events{0};       // relaxed: statistic
  std::atomic<uint64_t> recoveries{0};         // relaxed: statistic
  std::atomic<int64_t> first_stale_age_ns{0};  // relaxed: statistic
  // Send thread.
  std::atomic<uint64_t> commands_written{0};    // relaxed: statistic
  std::atomic<uint64_t> commands_coalesced{0};  // relaxed: statistic
  std::atomic<uint64_t> write_errors{0};        // relaxed: statistic
  // Receive thread.
  std::atomic<uint64_t> received{0};         // relaxed: statistic
  std::atomic<uint64_t> accepted{0};         // relaxed: statistic
  std::atomic<uint64_t> bad_crc{0};          // relaxed: statistic
  std::atomic<uint64_t> bad_header{0};       // relaxed: statistic
  std::atomic<uint64_t> wrong_size{0};       // relaxed: statistic
  std::atomic<uint64_t> nan{0};              // relaxed: statistic
  std::atomic<uint64_t> bad_names{0};        // relaxed: statistic
  std::atomic<uint64_t> out_of_order{0};     // relaxed: statistic
  std::atomic<uint64_t> clock_jumps{0};      // relaxed: statistic
  std::atomic<uint64_t> writer_changes{0};   // relaxed: statistic
  std::atomic<uint64_t> foreign_events{0};   // relaxed: statistic
  std::atomic<uint32_t> command_writers{0};  // relaxed: statistic
  std::atomic<int64_t> last_rtt_ns{0};       // relaxed: statistic
  std::atomic<uint64_t> round_trips{0};      // relaxed: statistic
  // relaxed: a stand-alone flag (another writer is on the command topic) read by the RT
  // thread; no other data is published with it.
  std::atomic<bool> foreign_present{false};
};

DdsHal::DdsHal(DdsHalConfig cfg, config::RobotConfig robot)
    : cfg_(std::move(cfg)),
      robot_(std::move(robot)),
      n_(static_cast<uint32_t>(robot_.joints.size())),
      ctr_(std::make_unique<Counters>()),
      timeout_ns_(static_cast<int64_t>(std::llround(cfg_.state_timeout_s * 1e9))) {}

DdsHal::~DdsHal() {
  stopThreads();
  waitset_.reset();
  read_cond_.reset();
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
  auto p = comms::dds::Participant::create(cfg_.participant);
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
  auto r = participant_->reader(state_topic_, cfg_.state_qos);
  if (!r) return makeError("dds: state reader on '" + cfg_.state_topic + "': " + r.error());
  reader_ = std::move(r.value());
  // Best-effort monitor on our own command topic: it matches every writer there (ours
  // included), so more than one matched writer means somebody else commands the robot.
  auto m = participant_->reader(command_topic_,
                                comms::dds::defaultQos(comms::dds::QosProfile::kCommand));
  if (!m) return makeError("dds: command topic monitor: " + m.error());
  monitor_ = std::move(m.value());

  const dds_entity_t ws = dds_create_waitset(participant_->get());
  if (ws < 0) return comms::dds::ddsError("dds: dds_create_waitset", ws);
  waitset_ = comms::dds::Entity(ws);
  const dds_entity_t rc = dds_create_readcondition(reader_.get(), DDS_ANY_STATE);
  if (rc < 0) return comms::dds::ddsError("dds: dds_create_readcondition", rc);
  read_cond_ = comms::dds::Entity(rc);
  if (const dds_return_t a = dds_waitset_attach(ws, rc, 0); a != DDS_RETCODE_OK) {
    return comms::dds::ddsError("dds: dds_waitset_attach", a);
  }
  dds_set_status_mask(monitor_.get(), DDS_SUBSCRIPTION_MATCHED_STATUS);
  if (const dds_return_t a = dds_waitset_attach(ws, monitor_.get(), 1); a != DDS_RETCODE_OK) {
    return comms::dds::ddsError("dds: dds_waitset_attach(monitor)", a);
  }
  const size_t words = (profile_->stateType()->m_size + sizeof(uint64_t) - 1) / sizeof(uint64_t);
  rx_buf_.assign(words, 0);
  ring_ = std::make_unique<base::SpscRing<TxEntry>>(cfg_.command_ring);
  rtt_.reserve(cfg_.profile == WireProfileKind::kDriftNative ? kRttCapacity : 0);
  return {};
}

Result<void> DdsHal::activate() {
  if (!participant_) return makeError("dds: activate() before configure()");
  if (active_) return {};
  // relaxed: the threads are started after this store (thread creation synchronises).
  running_.store(true, std::memory_order_relaxed);
  rx_thread_ = std::thread([this] { receiveLoop(); });
  tx_thread_ = std::thread([this] { sendLoop(); });
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(cfg_.activate_timeout_s);
  while (board_.version() == 0) {
    if (ctr_->bad_names.load(std::memory_order_relaxed) > 0) {  // relaxed: statistic
      const std::string err = profile_->mappingError();
      stopThreads();
      return makeError("dds: " + cfg_.state_topic + ": " + err);
    }
    if (std::chrono::steady_clock::now() > deadline) {
      const DdsHalCounters c = counters();
      stopThreads();
      return makeError("dds: no valid state on '" + cfg_.state_topic + "' within " +
                       std::to_string(cfg_.activate_timeout_s) + " s (received " +
                       std::to_string(c.samples_received) + ", bad_crc " +
                       std::to_string(c.bad_crc) + ", bad_header " + std::to_string(c.bad_header) +
                       ", wrong_size " + std::to_string(c.wrong_size) + ", nan " +
                       std::to_string(c.nan) +
                       "): is the robot (or drift-ddspeer) running on domain " +
                       std::to_string(cfg_.participant.domain_id) + "?");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  last_version_ = 0;
  last_fresh_ns_ = base::monotonicNs();
  stale_ = false;
  active_ = true;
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
  add("state_timeout_us", timeout_ns_ / 1000);
  return s;
}

void DdsHal::stopThreads() {
  // release: pairs with the loops' acquire loads; they exit at their next check.
  running_.store(false, std::memory_order_release);
  // release: wakes the send thread out of its futex wait.
  tx_wake_.fetch_add(1, std::memory_order_release);
  tx_wake_.notify_one();
  if (tx_thread_.joinable()) tx_thread_.join();
  if (rx_thread_.joinable()) rx_thread_.join();
}

// RT-safe
HalStatus DdsHal::read(RobotState& state) noexcept {
  const int64_t now = base::monotonicNs();
  RxEntry e;
  uint64_t version = 0;
  bool fresh = false;
  if (board_.readFromRT(e, version) && version != last_version_) {
    last_version_ = version;
    if (now - e.state.stamp_ns <= timeout_ns_) {
      state = e.state;
      last_fresh_ns_ = e.state.stamp_ns;
      fresh = true;
    }
  }
  HalStatus status = HalStatus::kNoData;
  if (fresh) {
    status = e.fault != 0 ? HalStatus::kFault : HalStatus::kOk;
  } else if (now - last_fresh_ns_ > timeout_ns_) {
    status = HalStatus::kStale;
  }
  if (status == HalStatus::kStale && !stale_) {
    stale_ = true;
    if (ctr_->first_stale_age_ns.load(std::memory_order_relaxed) == 0) {  // relaxed: statistic
      ctr_->first_stale_age_ns.store(now - last_fresh_ns_, std::memory_order_relaxed);
    }
    ctr_->stale_events.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  } else if (fresh && stale_) {
    stale_ = false;
    ctr_->recoveries.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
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
  TxEntry e;
  e.cmd = cmd;
  e.seq = ++tx_seq_;
  e.stamp_ns = base::monotonicNs();
  if (!ring_->tryPush(e)) {
    ctr_->ring_full_drops.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    return HalStatus::kError;
  }
  ctr_->commands_pushed.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  // release: pairs with the send thread's acquire load; then a non-blocking futex wake.
  tx_wake_.fetch_add(1, std::memory_order_release);
  tx_wake_.notify_one();
  return HalStatus::kOk;
}

void DdsHal::sendLoop() {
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
      tx_wake_.wait(seen, std::memory_order_acquire);  // acquire: as the load above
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

void DdsHal::receiveLoop() {
  const dds_topic_descriptor_t* desc = profile_->stateType();
  const bool flat = cfg_.profile != WireProfileKind::kRos2Control;  // no sequences or strings
  checkCommandWriters();
  // acquire: pairs with stopThreads()' release store.
  while (running_.load(std::memory_order_acquire)) {
    dds_waitset_wait(waitset_.get(), nullptr, 0, DDS_MSECS(20));
    checkCommandWriters();
    for (;;) {
      // Flat (pointer-free) types are zeroed before each take so that struct padding is zero
      // for the CRC; types with sequences keep their buffers between takes.
      if (flat) std::memset(rx_buf_.data(), 0, rx_buf_.size() * sizeof(uint64_t));
      void* samples[1] = {rx_buf_.data()};
      dds_sample_info_t info{};
      const dds_return_t n = dds_take(reader_.get(), samples, &info, 1, 1);
      if (n <= 0) break;
      if (!info.valid_data) continue;
      handleState(rx_buf_.data(), info, base::monotonicNs());
    }
  }
  if (!flat) dds_sample_free(rx_buf_.data(), desc, DDS_FREE_CONTENTS);
  std::fill(rx_buf_.begin(), rx_buf_.end(), 0);
}

void DdsHal::handleState(const void* sample, const dds_sample_info_t& info, int64_t now) {
  auto& c = *ctr_;
  c.received.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  RxEntry e{};
  StateMeta meta;
  Verdict v = profile_->decodeState(sample, e.state, meta);
  if (v == Verdict::kOk && !finiteState(e.state)) v = Verdict::kNan;
  switch (v) {
    case Verdict::kOk:
      break;
    case Verdict::kBadCrc:
      c.bad_crc.fetch_add(1, std::memory_order_relaxed);
      return;
    case Verdict::kBadHeader:
      c.bad_header.fetch_add(1, std::memory_order_relaxed);
      return;
    case Verdict::kWrongSize:
      c.wrong_size.fetch_add(1, std::memory_order_relaxed);
      return;
    case Verdict::kNan:
      c.nan.fetch_add(1, std::memory_order_relaxed);
      return;
    case Verdict::kBadNames:
      c.bad_names.fetch_add(1, std::memory_order_relaxed);
      return;
  }
  if (info.publication_handle != last_writer_) {
    // A new robot process (or a restarted one): its sequence and clock start afresh.
    if (last_writer_ != 0) c.writer_changes.fetch_add(1, std::memory_order_relaxed);
    last_writer_ = info.publication_handle;
    have_seq_ = false;
    have_stamp_ = false;
  }
  if (meta.has_seq) {
    if (have_seq_ && meta.seq <= last_seq_) {
      c.out_of_order.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
      return;
    }
    have_seq_ = true;
    last_seq_ = meta.seq;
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
  }
  e.state.stamp_ns = now;
  e.fault = meta.fault;
  board_.writeFromNonRT(e);
  c.accepted.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
}

void DdsHal::checkCommandWriters() {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(monitor_.get(), &st) != DDS_RETCODE_OK) return;
  auto& c = *ctr_;
  c.command_writers.store(st.current_count, std::memory_order_relaxed);  // relaxed: statistic
  const bool foreign = st.current_count > 1;
  if (foreign && !foreign_) c.foreign_events.fetch_add(1, std::memory_order_relaxed);
  foreign_ = foreign;
  c.foreign_present.store(foreign, std::memory_order_relaxed);  // relaxed: see Counters
}

void DdsHal::describeCounters(HalCounterList& out) const {
  const Counters& c = *ctr_;
  out.add("dds.commands_pushed", c.commands_pushed, HalCounterKind::kTraffic);
  out.add("dds.ring_full_drops", c.ring_full_drops);
  out.add("dds.stale_events", c.stale_events);
  out.add("dds.recoveries", c.recoveries, HalCounterKind::kRecovery);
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
  return o;
}

}  // namespace drift::hal
