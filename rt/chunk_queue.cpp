#include "rt/chunk_queue.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "base/clock.hpp"
#include "base/process.hpp"

namespace drift::rt {

namespace {

using base::processAlive;

void countReject(std::atomic<uint64_t>* counters, RejectReason r) {
  const auto i = static_cast<uint32_t>(r);
  if (i < kRejectReasons) counters[i].fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

// ---------------------------------------------------------------- writer (non-RT)

Result<ChunkWriter> ChunkWriter::attach(ShmSegment& seg) {
  SegmentHeader* h = seg.header();
  const auto me = static_cast<uint32_t>(::getpid());
  uint32_t holder = h->writer_pid.load(std::memory_order_acquire);
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (holder != 0 && processAlive(holder)) {
      return makeError("chunk queue '" + seg.name() + "': writer lease is held by pid " +
                       std::to_string(holder) +
                       (holder == me ? " (this process already has a writer)" : ""));
    }
    // Free, or left by a dead process: take it over. acq_rel pairs with other attach() calls.
    if (h->writer_pid.compare_exchange_strong(holder, me, std::memory_order_acq_rel)) {
      h->lease_count.fetch_add(1, std::memory_order_relaxed);
      h->writer_heartbeat.fetch_add(1, std::memory_order_relaxed);
      ChunkWriter w(seg);
      w.pid_ = me;
      return w;
    }
  }
  return makeError("chunk queue '" + seg.name() + "': writer lease is contended");
}

ChunkWriter::ChunkWriter(ChunkWriter&& o) noexcept
    : seg_(o.seg_), pid_(o.pid_), next_slot_(o.next_slot_) {
  o.pid_ = 0;
}

ChunkWriter::~ChunkWriter() {
  if (pid_ == 0) return;
  uint32_t expect = pid_;
  // release: everything this writer published happens-before the next writer's attach.
  seg_->header()->writer_pid.compare_exchange_strong(expect, 0, std::memory_order_release);
}

uint64_t ChunkWriter::currentEpoch() const {
  return seg_->header()->epoch.load(std::memory_order_acquire);
}

int64_t ChunkWriter::currentStep() const {
  return seg_->telemetry()->current_step.load(std::memory_order_relaxed);
}

void ChunkWriter::heartbeat() {
  seg_->header()->writer_heartbeat.fetch_add(1, std::memory_order_relaxed);
}

uint32_t ChunkWriter::pickFreeSlot() const {
  const SegmentHeader* h = seg_->header();
  // seq_cst loads: ordered after our previous seq_cst store of `latest` (hazard-pointer rule).
  const uint64_t latest = h->latest.load(std::memory_order_seq_cst);
  const auto latest_slot = static_cast<uint32_t>(latest & 0xFFU);
  const bool any = latest != 0;
  const uint32_t h0 = h->hazard[0].load(std::memory_order_seq_cst);
  const uint32_t h1 = h->hazard[1].load(std::memory_order_seq_cst);
  const uint32_t cap = seg_->capacity();
  for (uint32_t n = 0; n < cap; ++n) {
    const uint32_t s = (next_slot_ + n) % cap;
    if ((any && s == latest_slot) || s == h0 || s == h1) continue;
    next_slot_ = (s + 1) % cap;
    return s;
  }
  return kNoSlot;  // unreachable with capacity >= 4
}

RejectReason ChunkWriter::validate(const ChunkMeta& m, std::span<const float> rows, uint32_t n_rows,
                                   std::span<const uint8_t> mask, uint64_t epoch) const {
  const uint32_t d = seg_->dims();
  if (n_rows == 0) return RejectReason::kEmpty;
  if (n_rows > seg_->horizon()) return RejectReason::kTooManyRows;
  if (rows.size() != static_cast<size_t>(n_rows) * d) return RejectReason::kBadDims;
  if (!mask.empty() && mask.size() != d) return RejectReason::kBadDims;
  for (uint8_t b : mask) {
    if (b > 1) return RejectReason::kBadMask;
  }
  if (m.prefix_len > n_rows || m.exec_offset > m.prefix_len) return RejectReason::kBadPrefix;
  for (float v : rows) {
    if (!std::isfinite(v)) return RejectReason::kNonFinite;
  }
  if (epoch != currentEpoch()) return RejectReason::kStaleEpoch;
  if (m.start_step + static_cast<int64_t>(n_rows) <= currentStep()) return RejectReason::kInPast;
  return RejectReason::kNone;
}

PublishResult ChunkWriter::publish(const ChunkMeta& meta, std::span<const float> rows,
                                   uint32_t n_rows, std::span<const uint8_t> mask) {
  SegmentHeader* h = seg_->header();
  TelemetryBlock* t = seg_->telemetry();
  PublishResult res;
  if (pid_ == 0 || h->writer_pid.load(std::memory_order_acquire) != pid_) {
    res.reason = RejectReason::kNoLease;
    countReject(t->publish_rejected, res.reason);
    return res;
  }
  const uint64_t epoch = meta.epoch != 0 ? meta.epoch : currentEpoch();
  res.reason = validate(meta, rows, n_rows, mask, epoch);
  if (res.reason != RejectReason::kNone) {
    countReject(t->publish_rejected, res.reason);
    return res;
  }
  const uint32_t slot = pickFreeSlot();
  SlotHeader* s = seg_->slot(slot);
  const uint64_t g = s->generation.load(std::memory_order_relaxed);
  const uint64_t odd = (g % 2 == 0) ? g + 1 : g + 2;  // a dead writer may have left it odd
  s->generation.store(odd, std::memory_order_relaxed);
  // Orders the odd generation before the payload stores below (seqlock writer side).
  std::atomic_thread_fence(std::memory_order_release);
  const uint64_t seq = h->writer_seq.fetch_add(1, std::memory_order_relaxed) + 1;
  s->seq = seq;
  s->epoch = epoch;
  s->start_step = meta.start_step;
  s->obs_step = meta.obs_step;
  s->rows = n_rows;
  s->dims = seg_->dims();
  s->prefix_len = meta.prefix_len;
  s->exec_offset = meta.exec_offset;
  s->created_ns = base::monotonicNs();
  s->source = meta.source;
  std::memcpy(seg_->slotRows(slot), rows.data(), rows.size_bytes());
  uint8_t* m = seg_->slotMask(slot);
  if (mask.empty()) {
    std::memset(m, 1, seg_->dims());
  } else {
    std::memcpy(m, mask.data(), mask.size());
  }
  // release: the payload happens-before any reader that acquires this generation.
  s->generation.store(odd + 1, std::memory_order_release);
  // seq_cst: pairs with the reader's hazard store + re-load (see header comment).
  h->latest.store((seq << 8) | slot, std::memory_order_seq_cst);
  h->writer_heartbeat.fetch_add(1, std::memory_order_relaxed);
  t->published.fetch_add(1, std::memory_order_relaxed);
  res.seq = seq;
  res.slot = slot;
  return res;
}

// ---------------------------------------------------------------- reader (RT)

ChunkReader::ChunkReader(ShmSegment& seg, config::LateChunkPolicy late_policy)
    : hdr_(seg.header()),
      seg_(&seg),
      dims_(seg.dims()),
      horizon_(seg.horizon()),
      capacity_(seg.capacity()),
      late_policy_(late_policy) {
  hdr_->hazard[0].store(kNoSlot, std::memory_order_seq_cst);
  hdr_->hazard[1].store(kNoSlot, std::memory_order_seq_cst);
}

void ChunkReader::setCandidateHazard(uint32_t slot) noexcept {
  // seq_cst: must be ordered before our re-load of `latest` (hazard-pointer rule).
  hdr_->hazard[1].store(slot, std::memory_order_seq_cst);
}

void ChunkReader::dropFromRT() noexcept {
  current_ = ChunkView{};
  // seq_cst (a release would do): our reads of the slot happen-before the writer reusing it.
  hdr_->hazard[0].store(kNoSlot, std::memory_order_seq_cst);
}

PollResult ChunkReader::reject(uint64_t latest, RejectReason why) noexcept {
  seen_latest_ = latest;
  pending_ = false;
  candidate_ = ChunkView{};
  setCandidateHazard(kNoSlot);
  PollResult r;
  r.event = PollResult::Event::kRejected;
  r.reason = why;
  r.seq = latest >> 8;
  return r;
}

PollResult ChunkReader::pollFromRT(int64_t k, uint64_t epoch) noexcept {
  if (current_.valid() && current_.epoch != epoch) dropFromRT();

  const uint64_t l = hdr_->latest.load(std::memory_order_seq_cst);
  if (l == 0) return {};
  PollResult result;

  if (l == seen_latest_) {
    if (!pending_) return {};
  } else {
    if (pending_) {
      // A validated candidate was never adopted before a newer chunk replaced it.
      result.superseded_seq = candidate_.seq;
      pending_ = false;
      candidate_ = ChunkView{};
    }
    const auto slot = static_cast<uint32_t>(l & 0xFFU);
    if (slot >= capacity_) return reject(l, RejectReason::kBadSlot);
    setCandidateHazard(slot);
    if (hdr_->latest.load(std::memory_order_seq_cst) != l) {
      // The writer moved on between our load and our hazard: look again next tick.
      setCandidateHazard(kNoSlot);
      return result;
    }
    const SlotHeader* s = seg_->slot(slot);
    ChunkView v;
    // acquire: pairs with the writer's release of the even generation (payload visible).
    v.generation = s->generation.load(std::memory_order_acquire);
    v.slot = slot;
    v.seq = s->seq;
    v.epoch = s->epoch;
    v.start_step = s->start_step;
    v.obs_step = s->obs_step;
    v.rows = s->rows;
    v.prefix_len = s->prefix_len;
    v.exec_offset = s->exec_offset;
    const uint32_t dims = s->dims;
    v.data = seg_->slotRows(slot);
    v.mask = seg_->slotMask(slot);
    std::atomic_thread_fence(std::memory_order_acquire);
    if ((v.generation & 1U) != 0 || s->generation.load(std::memory_order_relaxed) != v.generation ||
        v.seq != (l >> 8)) {
      return reject(l, RejectReason::kTorn);
    }
    if (dims != dims_) return reject(l, RejectReason::kBadDims);
    if (v.rows == 0) return reject(l, RejectReason::kEmpty);
    if (v.rows > horizon_) return reject(l, RejectReason::kTooManyRows);
    if (v.prefix_len > v.rows || v.exec_offset > v.prefix_len) {
      return reject(l, RejectReason::kBadPrefix);
    }
    if (v.epoch != epoch) return reject(l, RejectReason::kStaleEpoch);
    candidate_ = v;
    pending_ = true;
    seen_latest_ = l;
  }

  // A validated candidate (new, or waiting): adopt it once it covers k.
  if (candidate_.epoch != epoch) return reject(l, RejectReason::kStaleEpoch);
  if (k >= candidate_.start_step + static_cast<int64_t>(candidate_.rows)) {
    return reject(l, RejectReason::kInPast);
  }
  if (k < candidate_.start_step) {
    if (result.event == PollResult::Event::kNone) result.event = PollResult::Event::kPending;
    return result;
  }
  const bool late = candidate_.prefix_len > 0 &&
                    k >= candidate_.start_step + static_cast<int64_t>(candidate_.prefix_len);
  if (late && late_policy_ == config::LateChunkPolicy::kReject && current_.covers(k)) {
    // Keep the old chunk while it lasts; the late one stays a candidate for when it ends.
    if (late_reported_seq_ != candidate_.seq) {
      late_reported_seq_ = candidate_.seq;
      result.event = PollResult::Event::kRejected;
      result.reason = RejectReason::kLate;
      result.late = true;
      result.seq = candidate_.seq;
    } else {
      result.event = PollResult::Event::kPending;
    }
    return result;
  }
  measureSeam(k, result);
  // Adopt: hazard[0] takes the slot before hazard[1] lets go of it.
  hdr_->hazard[0].store(candidate_.slot, std::memory_order_seq_cst);
  current_ = candidate_;
  candidate_ = ChunkView{};
  pending_ = false;
  setCandidateHazard(kNoSlot);
  result.event = PollResult::Event::kAdopted;
  result.reason = RejectReason::kNone;
  result.late = late;
  result.delay = k - current_.obs_step;
  result.seq = current_.seq;
  return result;
}

void ChunkReader::measureSeam(int64_t k, PollResult& r) const noexcept {
  // Both chunks are protected here (old in hazard[0], new in hazard[1]). O(D).
  if (!current_.covers(k)) return;
  const auto io = static_cast<size_t>(k - current_.start_step);
  const auto in = static_cast<size_t>(k - candidate_.start_step);
  const float* o = current_.data + io * dims_;
  const float* n = candidate_.data + in * dims_;
  const bool slope = io + 1 < current_.rows && in + 1 < candidate_.rows;
  r.has_seam = true;
  // The DrifOv case (committed rows copied bit for bit) is settled by one memcmp; the float
  // loop below only runs when the rows differ.
  if (std::memcmp(n, o, (slope ? 2U : 1U) * dims_ * sizeof(float)) == 0) {
    r.seam_pos = 0.0f;
    r.seam_slope = 0.0f;
    return;
  }
  float dp = 0.0f;
  float ds = 0.0f;
  for (uint32_t j = 0; j < dims_; ++j) {
    dp = std::max(dp, std::abs(n[j] - o[j]));
    if (slope) ds = std::max(ds, std::abs((n[j + dims_] - n[j]) - (o[j + dims_] - o[j])));
  }
  r.seam_pos = dp;
  r.seam_slope = ds;
}

RowStatus ChunkReader::readRowFromRT(int64_t step, float* out) const noexcept {
  if (!current_.valid()) return RowStatus::kOutOfRange;
  const int64_t i = step - current_.start_step;
  if (i < 0 || i >= static_cast<int64_t>(current_.rows)) return RowStatus::kOutOfRange;
  // Copy and finiteness check in one branch-free pass (vectorises): a float is non-finite iff
  // its exponent bits are all ones.
  const float* src = current_.data + static_cast<size_t>(i) * dims_;
  uint32_t nonfinite = 0;
  for (uint32_t j = 0; j < dims_; ++j) {
    const float v = src[j];
    out[j] = v;
    uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    nonfinite |= static_cast<uint32_t>((bits & 0x7F800000U) == 0x7F800000U);
  }
  // Seqlock check: the row copy above happens-before this re-load of the generation.
  std::atomic_thread_fence(std::memory_order_acquire);
  if (seg_->slot(current_.slot)->generation.load(std::memory_order_relaxed) !=
      current_.generation) {
    return RowStatus::kTorn;
  }
  if (nonfinite != 0) return RowStatus::kNonFinite;
  return RowStatus::kOk;
}

}  // namespace drift::rt
