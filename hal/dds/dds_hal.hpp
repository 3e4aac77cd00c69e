#pragma once
// DdsHal: a robot that speaks DDS (Cyclone DDS C API), in one of the wire profiles of
// wire_profile.hpp, behind the RobotHal contract.
//
// Threads and hand-offs (by default no DDS call runs on the RT thread):
//   RT executor --write()--> SpscRing<TxEntry> --> send thread: encode + dds_write
//   (hal.dds.write_from_rt: write() encodes and calls dds_write itself; no ring, no send
//   thread; dds_write allocates, so this is an opt-in trade, docs/dds.md)
//   Cyclone receive thread: data-available listener -> dds_take -> validate, plausibility
//     -> LatestBoard<RxEntry> --read()--> RT
// The listener runs on the Cyclone thread that received the sample (no extra hop); the send
// thread and that receive thread get hal.dds.threads' priority and CPUs. Log lines go through
// an event ring to a logger thread (per-sample messages at the 1st, 2nd, 4th, 8th ... time).
// write() pushes into the lock-free ring and wakes the send thread with a bare futex (a
// non-blocking FUTEX_WAKE, skipped when the send thread is not asleep; base/futex.hpp); a full
// ring drops the command and counts it. read() copies the newest validated state from the
// seqlock board; with no new state it reports kNoData, and kStale once the newest accepted
// state is older than state_timeout (measured on the daemon's CLOCK_MONOTONIC at reception,
// so a robot's clock jump can neither fake nor hide staleness). Rejected samples (bad CRC,
// bad header, wrong size, NaN, joint names that do not match) are dropped and counted; a
// second writer on the command topic is counted and, by default, reported as kFault.
//
// Thread contract: configure/activate/deactivate and counters() from the owner (non-RT)
// thread; read()/write() from the RT thread only.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/spsc_ring.hpp"
#include "comms/dds/latest_board.hpp"
#include "comms/dds/participant.hpp"
#include "hal/dds/dds_events.hpp"
#include "hal/dds/dds_hal_config.hpp"
#include "hal/dds/wire_profile.hpp"
#include "hal/robot_hal.hpp"

namespace drift::hal {

struct DdsHalCounters {
  // RT thread.
  uint64_t commands_pushed = 0;
  uint64_t ring_full_drops = 0;
  uint64_t stale_events = 0;  // transitions into kStale
  uint64_t recoveries = 0;    // transitions from kStale back to fresh state
  // Send thread.
  uint64_t commands_written = 0;
  uint64_t commands_coalesced = 0;  // older ring entries skipped for a newer one
  uint64_t write_errors = 0;
  // Receive thread.
  uint64_t samples_received = 0;
  uint64_t samples_accepted = 0;
  uint64_t bad_crc = 0;
  uint64_t bad_header = 0;
  uint64_t wrong_size = 0;
  uint64_t nan = 0;
  uint64_t bad_names = 0;
  uint64_t out_of_order = 0;
  uint64_t clock_jumps = 0;
  uint64_t writer_changes = 0;         // state now comes from a different DDS writer
  uint64_t foreign_writer_events = 0;  // another writer appeared on the command topic
  uint32_t command_topic_writers = 0;  // writers currently matched on the command topic
  int64_t last_round_trip_ns = 0;      // native: command write -> echoing state received
  uint64_t round_trips = 0;            // native: states that echoed a new command
  int64_t first_stale_age_ns = 0;      // age of the newest state when kStale was first reported
  // Feedback checks (docs/safety.md).
  uint64_t nan_ignored = 0;          // samples with a non-finite value in an unused interface
  uint64_t implausible = 0;          // samples refused: position, velocity or jump out of bounds
  uint64_t plausibility_faults = 0;  // faults latched by the checks (nan or implausible)
  uint32_t extra_joints = 0;         // joints in the state message the robot config does not have
  uint64_t commands_withheld = 0;    // not sent: robot stale, or a step beyond command_bound
  // Scheduling of the DDS threads (0 = applied or not asked for, else the errno).
  int send_sched_error = 0;
  int receive_sched_error = 0;
};

class DdsHal final : public RobotHal {
 public:
  DdsHal(DdsHalConfig cfg, config::RobotConfig robot);
  ~DdsHal() override;

  std::string name() const override;
  HalCapabilities capabilities() const override;

  Result<void> configure() override;
  Result<void> activate() override;
  Result<void> deactivate() override;

  HalStatus read(RobotState& state) noexcept override;    // RT-safe
  HalStatus write(const Command& cmd) noexcept override;  // RT-safe

  // driftctl reset after a plausibility fault (dds_hal_rx.cpp): succeeds once every sample of
  // the last hal.dds.feedback.recovery_ms was plausible, refused naming the check otherwise.
  bool requestRecovery() override;
  RecoveryStatus recoveryStatus(std::string* reason) override;
  void clearFaultFromRT() noexcept override;  // RT-safe

  DdsHalCounters counters() const;
  // Every counter as "dds.<field>" (hal_counters.hpp); recoveries (stale -> fresh) are logged
  // by the daemon.
  void describeCounters(HalCounterList& out) const override;
  // One line with every counter (printed to stderr by deactivate()).
  std::string summary() const;
  // Formats and emits the queued log events now (the logger thread does it every 10 ms).
  void flushLog();
  const DdsHalConfig& config() const { return cfg_; }
  // Native profile: command round-trip samples in ns (valid after deactivate()).
  const std::vector<int64_t>& roundTripSamples() const { return rtt_; }
  // Native profile, owner thread (benchmarks): blocks until more than `seen` round trips have
  // been received (counters().round_trips) or `timeout_ns` passed; false on the timeout. A
  // futex wait, so a ping-pong benchmark takes no CPU from the robot side while it waits.
  bool waitForRoundTrip(uint64_t seen, int64_t timeout_ns) const;

 private:
  struct TxEntry {
    Command cmd;
    uint64_t seq;
    int64_t stamp_ns;
  };
  struct RxEntry {
    RobotState state;  // stamp_ns = CLOCK_MONOTONIC at reception
    uint32_t fault;
    uint32_t writer_epoch;  // writer changes before this sample (a restarted robot bumps it)
  };
  struct Counters;

  void sendLoop();
  HalStatus writeNow(const Command& cmd) noexcept;  // hal.dds.write_from_rt
  static void onDataAvailable(dds_entity_t reader, void* arg);
  static void onCommandTopicMatched(dds_entity_t reader,
                                    const dds_subscription_matched_status_t status, void* arg);
  void takeStates();
  void wakeRoundTripWaiters();
  void handleState(const void* sample, const dds_sample_info_t& info, int64_t now);
  // Receive thread: false = the sample is refused (counted, logged, fault latched).
  bool checkFeedback(RobotState& s, int64_t now);
  void refuseFeedback(DdsEventKind kind, uint32_t joint, uint8_t iface, double value, double bound,
                      int64_t now);
  void rxEvent(const DdsEvent& e);
  void dropped(Verdict v);
  void rtEvent(const DdsEvent& e) noexcept;
  void setCommandWriters(uint32_t current);
  void applySchedToThisThread(std::atomic<int>& result) const;
  void loggerLoop();
  std::string describe(const DdsEvent& e) const;
  void stopThreads();

  DdsHalConfig cfg_;
  config::RobotConfig robot_;
  uint32_t n_;
  std::unique_ptr<WireProfile> profile_;
  std::unique_ptr<comms::dds::Participant> participant_;
  comms::dds::Entity command_topic_, state_topic_, writer_, reader_, monitor_;
  std::vector<uint64_t> rx_buf_;  // zeroed deserialisation target (receive thread)
  std::unique_ptr<base::SpscRing<TxEntry>> ring_;
  comms::dds::LatestBoard<RxEntry> board_;
  std::unique_ptr<Counters> ctr_;
  std::vector<int64_t> rtt_;  // receive thread while running; owner after deactivate()

  DdsEventRing rx_events_{64};  // receive thread -> logger
  DdsEventRing rt_events_{64};  // RT thread -> logger
  std::mutex log_mu_;           // serialises the two consumers (logger, flushLog)

  std::thread tx_thread_, logger_;
  // relaxed: stop flag of the logger thread; join() orders everything else.
  std::atomic<bool> logger_running_{false};
  // release/acquire: set by the receive path before it publishes the first state of a run,
  // cleared by the owner; guards the listener against callbacks outside activate..deactivate.
  std::atomic<bool> receiving_{false};
  // release/acquire: a feedback check latched a fault; fault_* below are written before it.
  std::atomic<bool> feedback_fault_{false};
  DdsEvent fault_event_{};  // receive thread before feedback_fault_, owner after it
  // Recovery. Receive thread -> owner, relaxed: plausible_since_ns_ (reception time of the first
  // plausible sample after the last refused one, 0 while refused) and last_checked_ns_ are
  // stand-alone times; refusal_ (seqlock) the last refused sample, for the refusal's reason.
  std::atomic<int64_t> plausible_since_ns_{0};
  std::atomic<int64_t> last_checked_ns_{0};
  comms::dds::LatestBoard<DdsEvent> refusal_;
  int64_t recovery_req_ns_ = 0;                      // owner thread
  RecoveryStatus recovery_ = RecoveryStatus::kIdle;  // owner thread
  // release (owner, recovery decided) / acq_rel exchange (RT, clearFaultFromRT): the RT thread
  // clears feedback_fault_ only after a recovery the owner accepted.
  std::atomic<bool> recovery_done_{false};
  // release/acquire: the owner's stop request; pairs with the DDS threads' loads.
  std::atomic<bool> running_{false};
  // Round-trip wake-up for waitForRoundTrip(): the receive path bumps echo_word_ after each
  // round trip (native profile) and issues FUTEX_WAKE only while echo_waiters_ is non-zero
  // (driftd never waits: one atomic increment and one load). seq_cst on both sides (waiter:
  // waiters++ then load the word; receiver: word++ then load waiters) so that neither misses
  // the other's store.
  mutable std::atomic<uint32_t> echo_word_{0};
  mutable std::atomic<uint32_t> echo_waiters_{0};
  // Bumped by the RT thread after every push; the send thread futex-waits on it (base/futex.hpp)
  // with tx_waiting_ set, and write() issues the FUTEX_WAKE only while tx_waiting_ is set.
  // seq_cst on both sides (RT: bump the word, then load the flag; send thread: set the flag,
  // then load the word) so that neither misses the other; the bump also publishes the pushed
  // ring slot to the send thread's acquire load.
  std::atomic<uint32_t> tx_wake_{0};
  std::atomic<bool> tx_waiting_{false};

  // Receive-thread state (listener callbacks of one reader are serialised by Cyclone).
  dds_instance_handle_t last_writer_ = 0;
  bool first_writer_seen_ = false;
  bool have_prev_q_ = false;
  std::array<double, kMaxJoints> prev_q_{};
  int64_t prev_q_ns_ = 0;
  uint32_t writer_epoch_ = 0;
  std::array<uint64_t, 6> dropped_events_{}, dropped_logged_{};  // per Verdict
  uint64_t nan_events_ = 0, implausible_events_ = 0, nan_logged_ = 0, implausible_logged_ = 0;
  bool extra_logged_ = false;
  std::atomic<int> rx_sched_{
      -1};  // relaxed: errno of the receive thread's scheduling (-1 = not yet)
  std::atomic<int> tx_sched_{-1};  // relaxed: errno of the send thread's scheduling (-1 = not yet)
  bool have_seq_ = false;
  uint64_t last_seq_ = 0;
  bool have_stamp_ = false;
  int64_t last_src_ns_ = 0, last_local_ns_ = 0;
  uint64_t last_echo_seq_ = 0;
  bool foreign_ = false;

  // RT-thread state.
  bool active_ = false;
  uint64_t tx_seq_ = 0;
  uint64_t last_version_ = 0;
  int64_t last_fresh_ns_ = 0;
  bool stale_ = false;
  bool guard_ = false;  // the next position command must lie within command_bound
  std::array<double, kMaxJoints> measured_{};  // last fresh position (clamped to the limits)
  uint64_t withheld_events_ = 0;
  uint32_t seen_writer_epoch_ = 0;
  int64_t timeout_ns_;
};

}  // namespace drift::hal
