#pragma once
// DdsHal's counters as atomics (private to hal/dds; DdsHal::counters() returns a plain copy).

#include <atomic>
#include <cstdint>

#include "hal/dds/dds_hal.hpp"

namespace drift::hal {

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
  std::atomic<uint64_t> received{0};             // relaxed: statistic
  std::atomic<uint64_t> accepted{0};             // relaxed: statistic
  std::atomic<uint64_t> bad_crc{0};              // relaxed: statistic
  std::atomic<uint64_t> bad_header{0};           // relaxed: statistic
  std::atomic<uint64_t> wrong_size{0};           // relaxed: statistic
  std::atomic<uint64_t> nan{0};                  // relaxed: statistic
  std::atomic<uint64_t> bad_names{0};            // relaxed: statistic
  std::atomic<uint64_t> out_of_order{0};         // relaxed: statistic
  std::atomic<uint64_t> clock_jumps{0};          // relaxed: statistic
  std::atomic<uint64_t> writer_changes{0};       // relaxed: statistic
  std::atomic<uint64_t> foreign_events{0};       // relaxed: statistic
  std::atomic<uint32_t> command_writers{0};      // relaxed: statistic
  std::atomic<int64_t> last_rtt_ns{0};           // relaxed: statistic
  std::atomic<uint64_t> round_trips{0};          // relaxed: statistic
  std::atomic<uint64_t> nan_ignored{0};          // relaxed: statistic
  std::atomic<uint64_t> implausible{0};          // relaxed: statistic
  std::atomic<uint64_t> plausibility_faults{0};  // relaxed: statistic
  std::atomic<uint32_t> extra_joints{0};         // relaxed: statistic
  // RT thread.
  std::atomic<uint64_t> commands_withheld{0};  // relaxed: statistic
  // relaxed: a stand-alone flag (another writer is on the command topic) read by the RT
  // thread; no other data is published with it.
  std::atomic<bool> foreign_present{false};
};

}  // namespace drift::hal
