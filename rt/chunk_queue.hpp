#pragma once
// The lock-free chunk queue: one writer (inference worker, trajectory source or an external
// process) publishes action chunks into the shm segment; the executor (hard RT) adopts them.
//
// Mechanism (proof sketch in docs/queue.md):
//  * capacity >= 4 slots. The writer fills a slot that is neither the newest published one
//    (`latest`) nor one of the two slots the reader has announced in `hazard[0..1]`, then
//    releases the slot's even generation and seq_cst-stores `latest = seq<<8 | slot`.
//  * The reader seq_cst-loads `latest`, announces the slot in hazard[1], and re-loads `latest`;
//    only if it is unchanged does it look at the slot (hazard-pointer rule: any later free-slot
//    choice of the writer sees the hazard; any earlier one had already been published).
//    Adopting moves the slot into hazard[0]. The reader never copies a whole chunk.
//  * A writer killed mid-write leaves an odd generation in a slot that `latest` never names, so
//    a partial chunk is never executed. The reader also re-checks the generation after each row
//    copy, so even a writer that breaks the protocol cannot make it execute a torn row.

#include <array>
#include <cstdint>
#include <span>

#include "base/result.hpp"
#include "config/config.hpp"
#include "rt/executor_snapshot.hpp"
#include "rt/shm_segment.hpp"

namespace drift::rt {

struct ChunkMeta {
  int64_t start_step = 0;    // absolute step of row 0
  int64_t obs_step = 0;      // step of the observation it was computed from
  uint32_t prefix_len = 0;   // L committed rows (copied bit-identically from the queue)
  uint32_t exec_offset = 0;  // d_est it was conditioned on
  uint64_t epoch = 0;        // epoch of the snapshot; 0 = the current epoch at publish
  uint32_t source = 0;       // informational tag
};

struct PublishResult {
  RejectReason reason = RejectReason::kNone;  // kNone = published
  uint64_t seq = 0;
  uint32_t slot = kNoSlot;
  bool ok() const { return reason == RejectReason::kNone; }
};

// Values (rows * dims) the executor validates per tick while a chunk is not needed yet (it
// starts later, or the held chunk still covers the step): adoption itself then costs the
// token check only. A chunk needed at once is validated in full on that tick (<= H * D).
inline constexpr uint32_t kValidateValuesPerTick = 2048;

// Heartbeat age after which a lease counts as expired when the executor has not set one yet.
inline constexpr int64_t kDefaultLeaseTimeoutNs = 1'000'000'000;

// Thread contract: one thread of one process at a time (enforced by the writer lease).
// Non-RT: may take microseconds (validation is O(rows * dims)).
class ChunkWriter {
 public:
  // Takes the writer lease: free, or held by a writer whose heartbeat is older than the
  // segment's lease timeout (dead, stopped, or in another PID namespace and gone quiet). Fails
  // while the holder's heartbeat is fresh. Each acquisition gets a new token (docs/queue.md).
  static Result<ChunkWriter> attach(ShmSegment& seg);
  ChunkWriter(ChunkWriter&& o) noexcept;
  ChunkWriter& operator=(ChunkWriter&&) = delete;
  ChunkWriter(const ChunkWriter&) = delete;
  ChunkWriter& operator=(const ChunkWriter&) = delete;
  ~ChunkWriter();

  // rows: rows * dims float32 values, row-major, physical units. mask: dims bytes (1 = the
  // coordinate is valid/executed), or empty for all valid. Validates, then publishes.
  PublishResult publish(const ChunkMeta& meta, std::span<const float> rows, uint32_t n_rows,
                        std::span<const uint8_t> mask);

  uint64_t currentEpoch() const;
  int64_t currentStep() const;
  // Stamps the heartbeat; false (and no stamp) once the lease has passed to another writer.
  bool heartbeat();
  // True while the segment's lease token is still ours.
  bool holdsLease() const;
  uint64_t token() const { return token_; }
  const ShmSegment& segment() const { return *seg_; }

 private:
  explicit ChunkWriter(ShmSegment& seg) : seg_(&seg) {}
  uint32_t pickFreeSlot() const;
  RejectReason validate(const ChunkMeta& m, std::span<const float> rows, uint32_t n_rows,
                        std::span<const uint8_t> mask, uint64_t epoch) const;

  ShmSegment* seg_;
  uint64_t token_ = 0;  // 0 = moved from
  mutable uint32_t next_slot_ = 0;
};

// What the executor refuses beyond the wire checks: rows outside the joint limits by more than
// `margin`, or a step between consecutive rows larger than `max_step` (from the velocity limit).
// Coordinates with mask 0 are not executed and not checked (finiteness is checked for all).
struct ChunkLimits {
  bool enabled = false;
  std::array<float, kMaxJoints> lower{};
  std::array<float, kMaxJoints> upper{};
  std::array<float, kMaxJoints> max_step{};
};
// From the robot's joints: [min - margin, max + margin], max_step = velocity_factor *
// velocity_max / action_hz.
ChunkLimits chunkLimitsFor(const config::Config& cfg);

struct ReaderOptions {
  config::LateChunkPolicy late_policy = config::LateChunkPolicy::kAccept;
  int64_t lease_timeout_ns = kDefaultLeaseTimeoutNs;
  ChunkLimits limits{};
};

// A chunk as the executor holds it: points into its shm slot (protected by hazard[0]).
struct ChunkView {
  uint32_t slot = kNoSlot;
  uint64_t seq = 0;
  uint64_t generation = 0;
  uint64_t epoch = 0;
  int64_t start_step = 0;
  int64_t obs_step = 0;
  uint32_t rows = 0;
  uint32_t prefix_len = 0;
  uint32_t exec_offset = 0;
  uint64_t lease_token = 0;
  const float* data = nullptr;
  const uint8_t* mask = nullptr;
  bool valid() const { return slot != kNoSlot; }
  bool covers(int64_t k) const { return valid() && k >= start_step && k < start_step + rows; }
};

struct PollResult {
  enum class Event : uint8_t { kNone, kAdopted, kRejected, kPending };
  Event event = Event::kNone;
  RejectReason reason = RejectReason::kNone;
  bool late = false;
  int64_t delay = 0;  // arrival step - obs_step of an adopted chunk (docs/queue.md)
  uint64_t seq = 0;
  uint64_t superseded_seq = 0;  // a validated candidate replaced before it could start
  // Seam at an adoption that replaces a chunk still covering k: max over coordinates of
  // |new(k) - old(k)| (position, units) and of the per-step slope difference (units/step).
  bool has_seam = false;
  float seam_pos = 0.0f;
  float seam_slope = 0.0f;
};

enum class RowStatus : uint8_t { kOk, kOutOfRange, kTorn, kNonFinite };

// Thread contract: the executor thread only. Every member function is RT-safe: bounded steps,
// no locks, no syscalls, no allocation.
class ChunkReader {
 public:
  // Non-RT (before the loop): also stores the lease timeout into the segment for writers.
  ChunkReader(ShmSegment& seg, const ReaderOptions& opt);
  ChunkReader(ShmSegment& seg, config::LateChunkPolicy late_policy);

  // RT-safe. Looks for a newer chunk and adopts it if it covers step k (see the adoption
  // rule in docs/queue.md). Drops the held chunk if the epoch moved on. A refused newest
  // chunk never evicts the held one. now_ns: CLOCK_MONOTONIC (heartbeat age), -1 = read it.
  PollResult pollFromRT(int64_t k, uint64_t epoch, int64_t now_ns = -1) noexcept;
  // RT-safe. Copies the D coordinates of the row for absolute step `step` into out[0..D).
  RowStatus readRowFromRT(int64_t step, float* out) const noexcept;
  // RT-safe. Forgets the held chunk (after a bad row, a reset or a fault).
  void dropFromRT() noexcept;

  const ChunkView& current() const { return current_; }
  // The queue's `latest` value last inspected (adopted, pending or refused); 0 = none yet.
  uint64_t seenLatest() const { return seen_latest_; }
  uint32_t dims() const { return dims_; }

  // RT-safe. The state between ticks (rt/executor_snapshot.hpp).
  void snapshotFromRT(ReaderSnapshot& out) const noexcept;
  // Non-RT, before the loop (driftd --replay): takes `s` back, with the held chunk and the
  // candidate republished into slots `held_slot` / `candidate_slot` of this segment (kNoSlot:
  // none). Fails if a slot does not hold a consistent chunk.
  Result<void> restore(const ReaderSnapshot& s, uint32_t held_slot, uint32_t candidate_slot);

 private:
  Result<ChunkView> viewOf(uint32_t slot) const;
  PollResult reject(uint64_t latest, RejectReason why) noexcept;
  bool leaseValid(uint64_t slot_token, int64_t now_ns) const noexcept;
  RejectReason checkMaskAndLimits(const ChunkView& v) noexcept;
  void validateRows(uint32_t end) noexcept;
  RejectReason rowVerdict() const noexcept;
  bool deferrable(int64_t k) const noexcept;
  void setCandidateHazard(uint32_t slot) noexcept;
  void measureSeam(int64_t k, PollResult& r) const noexcept;

  SegmentHeader* hdr_;
  ShmSegment* seg_;
  uint32_t dims_;
  uint32_t horizon_;
  uint32_t capacity_;
  config::LateChunkPolicy late_policy_;
  int64_t lease_timeout_ns_;
  ChunkLimits limits_;
  ChunkView current_{};
  ChunkView candidate_{};  // inspected, waiting for its rows' verdict or its start step
  // The candidate's rows [0, validated_rows_) were checked under candidate_.generation; the
  // verdict is only trusted while the slot still carries that generation (seqlock).
  uint32_t validated_rows_ = 0;
  int64_t arrival_k_ = 0;  // first step the candidate covered when seen
  uint32_t rows_per_tick_ = 1;
  uint32_t bad_bits_ = 0;  // kBadNonFinite | kBadLimits seen so far
  std::array<float, kMaxJoints> lo_{};
  std::array<float, kMaxJoints> hi_{};
  std::array<float, kMaxJoints> step_{};
  uint64_t seen_latest_ = 0;  // last `latest` value fully handled
  bool pending_ = false;
  uint64_t late_reported_seq_ = 0;
};

}  // namespace drift::rt
