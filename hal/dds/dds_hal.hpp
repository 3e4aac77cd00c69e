#pragma once
// DdsHal: a robot that speaks DDS (Cyclone DDS C API), in one of the wire profiles of
// wire_profile.hpp, behind the RobotHal contract.
//
// Threads and hand-offs (no DDS call ever runs on the RT thread):
//   RT executor --write()--> SpscRing<TxEntry> --> send thread: encode + dds_write
//   receive thread: waitset -> dds_take -> validate -> LatestBoard<RxEntry> --read()--> RT
// write() pushes into the lock-free ring and wakes the send thread with an atomic notify (a
// non-blocking FUTEX_WAKE, skipped by libstdc++ when the send thread is not waiting); a full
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
#include <string>
#include <thread>
#include <vector>

#include "base/spsc_ring.hpp"
#include "comms/dds/latest_board.hpp"
#include "comms/dds/participant.hpp"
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

  DdsHalCounters counters() const;
  // Every counter as "dds.<field>" (hal_counters.hpp); recoveries (stale -> fresh) are logged
  // by the daemon.
  void describeCounters(HalCounterList& out) const override;
  // One line with every counter (printed to stderr by deactivate()).
  std::string summary() const;
  const DdsHalConfig& config() const { return cfg_; }
  // Native profile: command round-trip samples in ns (valid after deactivate()).
  const std::vector<int64_t>& roundTripSamples() const { return rtt_; }

 private:
  struct TxEntry {
    Command cmd;
    uint64_t seq;
    int64_t stamp_ns;
  };
  struct RxEntry {
    RobotState state;  // stamp_ns = CLOCK_MONOTONIC at reception
    uint32_t fault;
  };
  struct Counters;

  void sendLoop();
  void receiveLoop();
  void handleState(const void* sample, const dds_sample_info_t& info, int64_t now);
  void checkCommandWriters();
  void stopThreads();

  DdsHalConfig cfg_;
  config::RobotConfig robot_;
  uint32_t n_;
  std::unique_ptr<WireProfile> profile_;
  std::unique_ptr<comms::dds::Participant> participant_;
  comms::dds::Entity command_topic_, state_topic_, writer_, reader_, monitor_;
  comms::dds::Entity waitset_, read_cond_;
  std::vector<uint64_t> rx_buf_;  // zeroed deserialisation target (receive thread)
  std::unique_ptr<base::SpscRing<TxEntry>> ring_;
  comms::dds::LatestBoard<RxEntry> board_;
  std::unique_ptr<Counters> ctr_;
  std::vector<int64_t> rtt_;  // receive thread while running; owner after deactivate()

  std::thread tx_thread_, rx_thread_;
  // release/acquire: the owner's stop request; pairs with the DDS threads' loads.
  std::atomic<bool> running_{false};
  // Bumped by the RT thread after every push (release: the pushed slot is visible to the send
  // thread's acquire load); the send thread futex-waits on it.
  std::atomic<uint32_t> tx_wake_{0};

  // Receive-thread state.
  dds_instance_handle_t last_writer_ = 0;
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
  int64_t timeout_ns_;
};

}  // namespace drift::hal
