#pragma once
// Byte layout of the driftd shared-memory segment (one segment per instance).
//
// Documented byte by byte in docs/queue.md so that a process in another language can be a
// chunk writer or an observer. Every struct here is standard-layout, fixed-size and
// static_asserted; every atomic is lock-free (so it works across processes).
//
//   offset 0                SegmentHeader     (immutable geometry + control atomics)
//   header.state_offset     StateBlock        (seqlock'd latest robot state, RT writes)
//   header.telemetry_offset TelemetryBlock    (counters + histograms, RT writes)
//   header.slots_offset     capacity x slot   (SlotHeader, rows float32[H*D], mask u8[D])

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "base/cache_line.hpp"
#include "base/limits.hpp"

namespace drift::config {
struct Config;
}  // namespace drift::config

namespace drift::rt {

using base::kCacheLine;
using base::kMaxJoints;

inline constexpr uint64_t kSegmentMagic = 0x3154524654464944ULL;  // "DIFTRFT1" little-endian
inline constexpr uint32_t kLayoutVersion = 3;
inline constexpr uint32_t kNoSlot = 0xFFFFFFFFU;
inline constexpr uint32_t kLatencyBins = 1024;  // 1 us bins; the last bin counts >= 1023 us
inline constexpr uint32_t kAdoptionLog = 256;   // ring of the last adoption events
inline constexpr uint32_t kRejectReasons = 16;
inline constexpr uint32_t kHalCounterSlots = 512;     // named HAL counters (docs/queue.md)
inline constexpr uint32_t kHalCounterNameBytes = 48;  // NUL-terminated, so 47 characters

// Why a chunk was refused, at publish (writer side) or at adoption (executor side).
enum class RejectReason : uint32_t {
  kNone = 0,
  kNonFinite = 1,     // a NaN/Inf value in the rows
  kBadDims = 2,       // dims != D of the segment
  kTooManyRows = 3,   // rows > H
  kEmpty = 4,         // rows == 0
  kInPast = 5,        // start_step + rows <= current step: nothing of it can still execute
  kStaleEpoch = 6,    // epoch != current epoch (a reset happened since its snapshot)
  kBadPrefix = 7,     // prefix_len > rows, or exec_offset > prefix_len
  kNoLease = 8,       // the publisher does not hold the writer lease
  kTorn = 9,          // slot generation changed under the reader (protocol violation)
  kBadSlot = 10,      // `latest` names a slot that does not exist
  kLate = 11,         // adopted after its committed prefix (late_chunk: reject)
  kSuperseded = 12,   // a newer chunk was published before this one could be adopted
  kBadMask = 13,      // mask bytes other than 0/1
  kOutOfLimits = 14,  // a row outside the joint limits (+ margin) or faster than they allow
};
const char* toString(RejectReason r);

enum class Lifecycle : uint32_t { kUnconfigured = 0, kInactive = 1, kActive = 2, kFault = 3 };
const char* toString(Lifecycle s);

enum class FaultCode : uint32_t {
  kNone = 0,
  kEstop = 1,          // driftctl estop / requestEstop()
  kOverruns = 2,       // rt.overrun_limit consecutive deadline misses
  kHalFault = 3,       // the HAL reported kFault
  kHalStale = 4,       // the HAL's state went stale (peer/motors silent)
  kNonFinite = 5,      // a non-finite value reached the safety filter
  kTrackingError = 6,  // |q - q_cmd| > executor.max_tracking_error
  kHalWrite = 7,       // the HAL refused commands repeatedly
};
const char* toString(FaultCode f);

// The delay governor's state (docs/inference.md "Delay governor"): 0 = released, else the
// fallback in force.
enum class GovernorMode : uint32_t { kReleased = 0, kHold = 1, kSlow = 2, kSync = 3 };
const char* toString(GovernorMode m);
// Why the governor engaged (bits of GovernorTelemetry::last_trigger).
inline constexpr uint32_t kGovernorTriggerDelay = 1;   // delay above the trained maximum offset
inline constexpr uint32_t kGovernorTriggerExpiry = 2;  // the committed prefix would expire

// kRecordStart/kRecordStop: driftctl record start|stop (the recorder, docs/recording.md).
enum class MailboxCommand : uint32_t {
  kNone = 0,
  kEstop = 1,
  kReset = 2,
  kRecordStart = 3,
  kRecordStop = 4
};
// kRefused: a reset the HAL could not back (its fault's cause persists); the reason is in the
// daemon's log ("reset refused: ...").
// kPending: acknowledged, the outcome follows (a reset waiting for the HAL's recovery).
enum class MailboxResult : uint32_t { kAccepted = 0, kRefused = 1, kPending = 2 };

struct alignas(kCacheLine) SegmentHeader {
  // --- geometry, written once by the creator before `ready` is released ---
  uint64_t magic;
  uint32_t layout_version;
  uint32_t header_bytes;
  uint32_t horizon;   // H
  uint32_t dims;      // D
  uint32_t capacity;  // chunk slots
  uint32_t joints;
  uint64_t layout_hash;
  uint64_t total_bytes;
  uint64_t state_offset;
  uint64_t telemetry_offset;
  uint64_t slots_offset;
  uint64_t slot_stride;
  uint64_t slot_rows_offset;  // from slot start
  uint64_t slot_mask_offset;  // from slot start
  double action_hz;
  uint32_t ticks_per_step;
  uint32_t owner_pid;  // driftd that created the segment
  // release by the creator after every field above is written; acquire by openers.
  std::atomic<uint32_t> ready;
  uint32_t reserved0;

  // --- control, written by driftd's non-RT supervisor ---
  // epoch: bumped on reset/e-stop; release-stored by the supervisor, acquire-loaded by the
  // executor (adoption) and by writers (stamped into chunks they publish).
  alignas(kCacheLine) std::atomic<uint64_t> epoch;
  // daemon_heartbeat: relaxed counter bumped by driftd once per status period (liveness only).
  std::atomic<uint64_t> daemon_heartbeat;

  // --- writer lease (single writer at a time; docs/queue.md "Lease and token") ---
  // writer_pid: relaxed store by the holder after it took the lease; informational only (a pid
  // means nothing across PID namespaces; liveness is the heartbeat's age).
  alignas(kCacheLine) std::atomic<uint32_t> writer_pid;
  uint32_t reserved1;
  // writer_heartbeat_ns: CLOCK_MONOTONIC of the holder's last heartbeat; relaxed stores by the
  // holder (at least every timeout / 4 and at every publish), relaxed loads by the executor and
  // by contenders (a stale value only makes a lease look older, never younger than it is).
  std::atomic<int64_t> writer_heartbeat_ns;
  // writer_seq: last chunk seq handed out; fetch_add (relaxed) by the lease holder only,
  // kept in shm so that seq stays monotonic across writer restarts.
  std::atomic<uint64_t> writer_seq;
  // lease_count: acquisitions so far; fetch_add (relaxed) by a contender, whose result + 1 is
  // its token, so tokens are unique and never reused.
  std::atomic<uint64_t> lease_count;
  // lease_token: token of the current holder, 0 = free. CAS'd (acq_rel) by a contender from a
  // free or expired value, by the holder back to 0 on release; acquire-loaded by the executor
  // at adoption (a slot must carry this token) and by the holder before each publish.
  std::atomic<uint64_t> lease_token;
  // lease_timeout_ns: heartbeat age after which the lease is expired (queue.
  // writer_lease_timeout_s); relaxed store by the executor before its loop starts, relaxed
  // loads by contenders; 0 = not yet set (writers assume 1 s).
  std::atomic<int64_t> lease_timeout_ns;

  // --- publication ---
  // latest = (seq << 8) | slot, 0 = nothing published yet. seq_cst store by the writer after
  // the slot's generation is released; seq_cst load by the reader (pairs with the hazards).
  alignas(kCacheLine) std::atomic<uint64_t> latest;

  // --- reader hazards (the executor's slots the writer must not overwrite) ---
  // hazard[0] = slot being executed, hazard[1] = candidate being inspected. seq_cst stores by
  // the executor; seq_cst loads by the writer when it picks a free slot (hazard-pointer rule).
  alignas(kCacheLine) std::atomic<uint32_t> hazard[2];

  // --- command mailbox (driftctl estop/reset), validated by the daemon ---
  // mailbox_cmd holds a MailboxCommand; a requester writes cmd then bumps mailbox_seq
  // (release); the daemon acquire-loads mailbox_seq, handles cmd, then stores mailbox_ack.
  alignas(kCacheLine) std::atomic<uint32_t> mailbox_cmd;
  // The daemon's verdict on the last handled command (MailboxResult), stored before the ack.
  std::atomic<uint32_t> mailbox_result;
  std::atomic<uint64_t> mailbox_seq;
  std::atomic<uint64_t> mailbox_ack;
};

struct alignas(kCacheLine) SlotHeader {
  // generation: odd while the writer fills the slot, even when complete. Writer stores odd
  // (relaxed) + release fence before filling, then even with release; the reader acquire-loads
  // it at adoption and re-checks it after every row copy (seqlock check).
  std::atomic<uint64_t> generation;
  uint64_t seq;          // monotonic chunk number
  uint64_t epoch;        // epoch the chunk was planned in
  int64_t start_step;    // absolute action step of row 0
  int64_t obs_step;      // step at which its observation was taken
  uint32_t rows;         // valid rows, 1..H
  uint32_t dims;         // must equal the segment's D
  uint32_t prefix_len;   // L: committed rows copied from the previous chunk
  uint32_t exec_offset;  // d_est the chunk was conditioned on (steps)
  int64_t created_ns;    // CLOCK_MONOTONIC at publish
  uint32_t source;       // writer-defined tag (strategy / source id), informational
  uint32_t reserved;
  uint64_t lease_token;  // the writer's lease token when it filled the slot
};

// One adoption as the executor measured it (the delay estimator's input).
struct AdoptionRecord {
  std::atomic<uint64_t> index;  // n-th adoption (1-based); written last with release
  std::atomic<uint64_t> seq;
  std::atomic<int64_t> step;  // k at adoption
  std::atomic<int64_t> obs_step;
  std::atomic<int64_t> start_step;
  std::atomic<int64_t> delay;  // k - obs_step, in steps (the measured delay)
  std::atomic<uint32_t> late;  // adopted after its committed prefix
  std::atomic<uint32_t> prefix_len;
  // Seam against the chunk it replaced at `step` (see PollResult); -1 = it replaced none.
  std::atomic<float> seam_pos;
  std::atomic<float> seam_slope;
};

// The delay governor of the built-in inference worker. Single writer: the worker thread (the
// chunk writer), relaxed stores after each completed request; relaxed loads by observers. All
// zero when the chunk source has no governor (trajectory, external writer).
struct alignas(kCacheLine) GovernorTelemetry {
  std::atomic<uint32_t> configured;        // 1 once a worker with a governor runs
  std::atomic<uint32_t> on_excess;         // configured fallback: 1 hold, 2 slow, 3 sync
  std::atomic<uint32_t> mode;              // GovernorMode in force now
  std::atomic<uint32_t> max_offset_steps;  // the bound in force (trained maximum offset)
  std::atomic<uint32_t> last_trigger;      // kGovernorTrigger* bits of the last governed chunk
  std::atomic<uint32_t> d_est;             // the worker's delay estimate, steps
  std::atomic<int64_t> last_excess_delay;  // steps, of the last governed chunk; -1 = none yet
  std::atomic<uint64_t> episodes;          // episodes of excess (rising edges)
  std::atomic<uint64_t> hold;              // chunks held back (fallback hold)
  std::atomic<uint64_t> slow;              // chunks stretched (fallback slow)
  std::atomic<uint64_t> sync;              // chunks planned in sync (fallback sync)
  std::atomic<uint64_t> delay_triggers;    // governed chunks whose delay exceeded the maximum
  std::atomic<uint64_t> expiry_triggers;   // governed chunks whose committed prefix expired
  std::atomic<int64_t> last_excess_step;   // step k of the last governed chunk; -1 = none yet
};

// One named HAL counter (hal/hal_counters.hpp). `name` and `kind` are written once by the
// daemon before the table's `count` is released; `value` is re-stored (relaxed) by the daemon's
// supervisor thread each wake-up (~50 Hz) and once after the HAL is deactivated.
struct HalCounterSlot {
  char name[kHalCounterNameBytes];  // NUL-terminated, NUL-padded
  std::atomic<uint64_t> value;      // signed counters as two's complement
  uint32_t kind;                    // 0 count, 1 gauge, 2 recovery (hal::HalCounterKind)
  uint32_t reserved;
};

struct alignas(kCacheLine) HalCounterTable {
  // count: slots [0, count) are described; release-stored once after their names, kinds and
  // hal_name are written, acquire-loaded by readers before they read the names.
  std::atomic<uint32_t> count;
  uint32_t capacity;              // kHalCounterSlots
  std::atomic<uint32_t> refused;  // counters the HAL listed that found no slot (relaxed)
  uint32_t reserved0;
  std::atomic<uint64_t> updates;  // export passes so far (relaxed)
  char hal_name[32];              // RobotHal::name(), NUL-terminated
  uint64_t reserved1;
  HalCounterSlot slots[kHalCounterSlots];
};

// Seqlock'd latest robot state. Written by the executor (RT) only.
struct alignas(kCacheLine) StateBlock {
  // seq: odd while the executor writes; see state_board.hpp for the protocol.
  std::atomic<uint64_t> seq;
  std::atomic<uint64_t> tick;
  std::atomic<int64_t> step;
  std::atomic<int64_t> stamp_ns;
  std::atomic<uint32_t> joints;
  std::atomic<uint32_t> reserved;
  std::atomic<double> position[kMaxJoints];
  std::atomic<double> velocity[kMaxJoints];
  std::atomic<double> effort[kMaxJoints];
  std::atomic<double> command[kMaxJoints];  // commanded position after the safety filter
};

// Counters and histograms. Single writer per field (the executor, or the chunk writer for the
// publish_* fields); relaxed stores/increments, relaxed loads by observers (monotonic
// counters need no ordering; a snapshot may mix adjacent ticks, which telemetry tolerates).
struct alignas(kCacheLine) TelemetryBlock {
  std::atomic<uint64_t> ticks;
  std::atomic<uint64_t> overruns;  // missed deadlines (periods skipped)
  std::atomic<uint64_t> max_consecutive_overruns;
  std::atomic<uint64_t> underruns;  // underrun episodes (no row for step k)
  std::atomic<uint64_t> underrun_ticks;
  std::atomic<uint64_t> adopted;
  std::atomic<uint64_t> late_accepted;
  std::atomic<uint64_t> late_rejected;
  std::atomic<uint64_t> hal_read_errors;
  std::atomic<uint64_t> hal_write_errors;
  std::atomic<uint64_t> safety_clamps;  // joint-ticks where the safety filter changed a value
  std::atomic<uint64_t> nonfinite_blocked;
  std::atomic<uint64_t> faults;  // fault latches
  std::atomic<uint64_t> resets;
  std::atomic<uint64_t> published;   // chunks accepted by ChunkWriter::publish
  std::atomic<uint32_t> lifecycle;   // Lifecycle
  std::atomic<uint32_t> fault_code;  // FaultCode of the latched fault
  std::atomic<int64_t> current_step;
  std::atomic<uint64_t> current_seq;  // seq of the chunk being executed (0 = none)
  std::atomic<uint64_t> current_epoch;
  std::atomic<int64_t> last_delay;    // steps, -1 = none yet
  std::atomic<int64_t> last_tick_ns;  // CLOCK_MONOTONIC of the last tick
  std::atomic<int64_t> max_lateness_ns;
  std::atomic<int64_t> start_ns;  // executor start
  std::atomic<double> motor_hz;
  std::atomic<double> max_tracking_error;  // rad, max over joints and time
  // Seams at adoptions that replaced a chunk still covering the step (see PollResult):
  std::atomic<uint64_t> seams_inside_prefix;   // adopted inside the committed prefix
  std::atomic<uint64_t> seams_inside_nonzero;  // ... with a non-zero position/slope seam
  std::atomic<double> max_seam_inside_prefix;  // units
  std::atomic<uint64_t> seams_outside_prefix;  // no prefix, or late
  std::atomic<double> max_seam_outside_prefix;
  std::atomic<uint64_t> rejected[kRejectReasons];          // at adoption
  std::atomic<uint64_t> publish_rejected[kRejectReasons];  // at publish
  std::atomic<uint64_t> lateness_hist[kLatencyBins];       // wake-up lateness, 1 us bins
  std::atomic<uint64_t> adoption_count;                    // == adopted, release after record
  AdoptionRecord adoptions[kAdoptionLog];
  GovernorTelemetry governor;  // written by the worker thread (see the struct)
  HalCounterTable hal;         // written by the supervisor thread (see the struct)
};

static_assert(std::atomic<uint64_t>::is_always_lock_free);
static_assert(std::atomic<int64_t>::is_always_lock_free);
static_assert(std::atomic<uint32_t>::is_always_lock_free);
static_assert(std::atomic<double>::is_always_lock_free);
static_assert(sizeof(std::atomic<uint64_t>) == 8 && sizeof(std::atomic<double>) == 8);
static_assert(sizeof(SegmentHeader) == 448, "SegmentHeader layout changed: bump kLayoutVersion");
static_assert(sizeof(SlotHeader) == 128, "SlotHeader layout changed: bump kLayoutVersion");
static_assert(offsetof(SegmentHeader, epoch) == 128);
static_assert(offsetof(SegmentHeader, writer_pid) == 192);
static_assert(offsetof(SegmentHeader, latest) == 256);
static_assert(offsetof(SegmentHeader, hazard) == 320);
static_assert(offsetof(SegmentHeader, mailbox_cmd) == 384);
static_assert(offsetof(SegmentHeader, writer_heartbeat_ns) == 200);
static_assert(offsetof(SegmentHeader, writer_seq) == 208);
static_assert(offsetof(SegmentHeader, lease_count) == 216);
static_assert(offsetof(SegmentHeader, lease_token) == 224);
static_assert(offsetof(SegmentHeader, lease_timeout_ns) == 232);
static_assert(offsetof(SegmentHeader, daemon_heartbeat) == 136);
static_assert(offsetof(SegmentHeader, mailbox_seq) == 392);
static_assert(offsetof(SegmentHeader, mailbox_ack) == 400);
static_assert(offsetof(SlotHeader, seq) == 8);
static_assert(offsetof(SlotHeader, epoch) == 16);
static_assert(offsetof(SlotHeader, start_step) == 24);
static_assert(offsetof(SlotHeader, obs_step) == 32);
static_assert(offsetof(SlotHeader, rows) == 40);
static_assert(offsetof(SlotHeader, dims) == 44);
static_assert(offsetof(SlotHeader, prefix_len) == 48);
static_assert(offsetof(SlotHeader, exec_offset) == 52);
static_assert(offsetof(SlotHeader, created_ns) == 56);
static_assert(offsetof(SlotHeader, source) == 64);
static_assert(offsetof(SlotHeader, lease_token) == 72);
static_assert(sizeof(AdoptionRecord) == 64);
// Offsets external clients rely on (tools/drift_shm.py, docs/queue.md).
static_assert(offsetof(TelemetryBlock, adopted) == 40);
static_assert(offsetof(TelemetryBlock, published) == 112);
static_assert(offsetof(TelemetryBlock, lifecycle) == 120);
static_assert(offsetof(TelemetryBlock, current_step) == 128);
static_assert(offsetof(TelemetryBlock, last_delay) == 152);
static_assert(offsetof(TelemetryBlock, underruns) == 24);
static_assert(offsetof(TelemetryBlock, safety_clamps) == 80);
static_assert(offsetof(TelemetryBlock, fault_code) == 124);
static_assert(offsetof(TelemetryBlock, current_seq) == 136);
static_assert(offsetof(TelemetryBlock, current_epoch) == 144);
static_assert(offsetof(TelemetryBlock, rejected) == 240);
static_assert(offsetof(TelemetryBlock, publish_rejected) == 368);
static_assert(offsetof(TelemetryBlock, lateness_hist) == 496);
static_assert(offsetof(TelemetryBlock, adoption_count) == 8688);
static_assert(offsetof(TelemetryBlock, adoptions) == 8696);
static_assert(offsetof(TelemetryBlock, governor) == 25088);
static_assert(offsetof(TelemetryBlock, hal) == 25216);
static_assert(sizeof(TelemetryBlock) == 58048);
static_assert(sizeof(GovernorTelemetry) == 128);
static_assert(offsetof(GovernorTelemetry, last_excess_delay) == 24);
static_assert(offsetof(GovernorTelemetry, episodes) == 32);
static_assert(offsetof(GovernorTelemetry, expiry_triggers) == 72);
static_assert(offsetof(GovernorTelemetry, last_excess_step) == 80);
static_assert(sizeof(HalCounterSlot) == 64);
static_assert(offsetof(HalCounterSlot, value) == 48);
static_assert(offsetof(HalCounterSlot, kind) == 56);
static_assert(offsetof(HalCounterTable, updates) == 16);
static_assert(offsetof(HalCounterTable, hal_name) == 24);
static_assert(offsetof(HalCounterTable, slots) == 64);
static_assert(offsetof(StateBlock, tick) == 8);
static_assert(offsetof(StateBlock, step) == 16);
static_assert(offsetof(StateBlock, stamp_ns) == 24);
static_assert(offsetof(StateBlock, joints) == 32);
static_assert(offsetof(StateBlock, position) == 40);
static_assert(offsetof(StateBlock, velocity) == 552);
static_assert(offsetof(StateBlock, effort) == 1064);
static_assert(offsetof(StateBlock, command) == 1576);
static_assert(sizeof(StateBlock) == 2112);
static_assert(offsetof(AdoptionRecord, delay) == 40);
static_assert(offsetof(AdoptionRecord, late) == 48);
static_assert(offsetof(AdoptionRecord, seam_slope) == 60);
static_assert(std::atomic<float>::is_always_lock_free);

// Geometry of a segment; everything else follows from it (see computeLayout()).
struct SegmentSpec {
  uint32_t horizon = 40;
  uint32_t dims = 0;
  uint32_t capacity = 4;
  uint32_t joints = 0;
  double action_hz = 50.0;
  uint32_t ticks_per_step = 20;
};

struct SegmentLayout {
  uint64_t state_offset;
  uint64_t telemetry_offset;
  uint64_t slots_offset;
  uint64_t slot_stride;
  uint64_t slot_rows_offset;
  uint64_t slot_mask_offset;
  uint64_t total_bytes;
  uint64_t hash;  // over the version, geometry and every offset/size above
};

SegmentLayout computeLayout(const SegmentSpec& spec);

// The segment geometry a driftd instance with this config uses (queue H, D, capacity; joints;
// rates).
SegmentSpec segmentSpecFor(const config::Config& cfg);

}  // namespace drift::rt
