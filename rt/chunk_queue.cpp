#include "rt/chunk_queue.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "base/clock.hpp"

namespace drift::rt {

namespace {

int64_t leaseTimeoutNs(const SegmentHeader* h) noexcept {
  const int64_t t = h->lease_timeout_ns.load(std::memory_order_relaxed);
  return t > 0 ? t : kDefaultLeaseTimeoutNs;
}

void countReject(std::atomic<uint64_t>* counters, RejectReason r) {
  const auto i = static_cast<uint32_t>(r);
  if (i < kRejectReasons) counters[i].fetch_add(1, std::memory_order_relaxed);
}

// RT-safe. The slot header's plain fields; the caller checks the generation around the copy.
void copyHeader(const SlotHeader& s, ChunkView& v) noexcept {
  v.seq = s.seq;
  v.epoch = s.epoch;
  v.start_step = s.start_step;
  v.obs_step = s.obs_step;
  v.rows = s.rows;
  v.prefix_len = s.prefix_len;
  v.exec_offset = s.exec_offset;
  v.lease_token = s.lease_token;
}

}  // namespace

// ---------------------------------------------------------------- writer (non-RT)

Result<ChunkWriter> ChunkWriter::attach(ShmSegment& seg) {
  SegmentHeader* h = seg.header();
  const int64_t timeout = leaseTimeoutNs(h);
  // acquire: pairs with the release half of the holder's CAS (its publishes happen-before ours).
  uint64_t held = h->lease_token.load(std::memory_order_acquire);
  for (int attempt = 0; attempt < 8; ++attempt) {
    const int64_t now = base::monotonicNs();
    const int64_t age = now - h->writer_heartbeat_ns.load(std::memory_order_relaxed);
    if (held != 0 && age < timeout) {
      const uint32_t pid = h->writer_pid.load(std::memory_order_relaxed);
      return makeError(
          "chunk queue '" + seg.name() + "': writer lease is held by pid " + std::to_string(pid) +
          " (token " + std::to_string(held) + ", heartbeat " + std::to_string(age / 1'000'000) +
          " ms ago, timeout " + std::to_string(timeout / 1'000'000) + " ms)" +
          (pid == static_cast<uint32_t>(::getpid()) ? "; this process may already have a writer"
                                                    : ""));
    }
    const uint64_t token = h->lease_count.fetch_add(1, std::memory_order_relaxed) + 1;
    // Fresh before the token changes, so the executor never sees our token with a stale stamp.
    h->writer_heartbeat_ns.store(now, std::memory_order_relaxed);
    // acq_rel: pairs with other contenders and with the previous holder's release.
    if (h->lease_token.compare_exchange_strong(held, token, std::memory_order_acq_rel)) {
      h->writer_pid.store(static_cast<uint32_t>(::getpid()), std::memory_order_relaxed);
      ChunkWriter w(seg);
      w.token_ = token;
      return w;
    }
  }
  return makeError("chunk queue '" + seg.name() + "': writer lease is contended");
}

ChunkWriter::ChunkWriter(ChunkWriter&& o) noexcept
    : seg_(o.seg_), token_(o.token_), next_slot_(o.next_slot_) {
  o.token_ = 0;
}

ChunkWriter::~ChunkWriter() {
  if (token_ == 0) return;
  uint64_t expect = token_;
  // release: everything this writer published happens-before the next writer's attach.
  seg_->header()->lease_token.compare_exchange_strong(expect, 0, std::memory_order_release,
                                                      std::memory_order_relaxed);
}

bool ChunkWriter::holdsLease() const {
  // acquire: pairs with a contender's CAS (we then see that the lease moved on).
  return token_ != 0 && seg_->header()->lease_token.load(std::memory_order_acquire) == token_;
}

uint64_t ChunkWriter::currentEpoch() const {
  return seg_->header()->epoch.load(std::memory_order_acquire);
}

int64_t ChunkWriter::currentStep() const {
  return seg_->telemetry()->current_step.load(std::memory_order_relaxed);
}

bool ChunkWriter::heartbeat() {
  if (!holdsLease()) return false;
  seg_->header()->writer_heartbeat_ns.store(base::monotonicNs(), std::memory_order_relaxed);
  return true;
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
  // The stamp goes first: a holder resuming after a stop is fresh again before its chunk is
  // inspected; one whose lease was taken meanwhile is refused here and, if it raced past this
  // check, by the executor (the slot carries the old token).
  if (!heartbeat()) {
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
  s->lease_token = token_;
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
  t->published.fetch_add(1, std::memory_order_relaxed);
  res.seq = seq;
  res.slot = slot;
  return res;
}

// ---------------------------------------------------------------- reader (RT)

ChunkLimits chunkLimitsFor(const config::Config& cfg) {
  ChunkLimits l;
  l.enabled = true;
  const double margin = cfg.executor.reject_margin;
  for (size_t j = 0; j < cfg.robot.joints.size() && j < kMaxJoints; ++j) {
    const auto& jc = cfg.robot.joints[j];
    l.lower[j] = static_cast<float>(jc.position_min - margin);
    l.upper[j] = static_cast<float>(jc.position_max + margin);
    l.max_step[j] = static_cast<float>(cfg.executor.reject_velocity_factor * jc.velocity_max /
                                       cfg.rates.action_hz);
  }
  return l;
}

ChunkReader::ChunkReader(ShmSegment& seg, const ReaderOptions& opt)
    : hdr_(seg.header()),
      seg_(&seg),
      dims_(seg.dims()),
      horizon_(seg.horizon()),
      capacity_(seg.capacity()),
      late_policy_(opt.late_policy),
      lease_timeout_ns_(opt.lease_timeout_ns),
      limits_(opt.limits) {
  hdr_->hazard[0].store(kNoSlot, std::memory_order_seq_cst);
  hdr_->hazard[1].store(kNoSlot, std::memory_order_seq_cst);
  // relaxed: writers read it at attach only; nothing is published through it.
  hdr_->lease_timeout_ns.store(lease_timeout_ns_, std::memory_order_relaxed);
}

ChunkReader::ChunkReader(ShmSegment& seg, config::LateChunkPolicy late_policy)
    : ChunkReader(seg, ReaderOptions{late_policy, kDefaultLeaseTimeoutNs, ChunkLimits{}}) {}

bool ChunkReader::leaseValid(uint64_t slot_token, int64_t now_ns) const noexcept {
  // acquire: pairs with the contender's CAS, so a token we compare against is the current one.
  const uint64_t token = hdr_->lease_token.load(std::memory_order_acquire);
  if (token == 0 || slot_token != token) return false;
  const int64_t age = now_ns - hdr_->writer_heartbeat_ns.load(std::memory_order_relaxed);
  return age <= lease_timeout_ns_;
}

namespace {
constexpr uint32_t kBadNonFinite = 1U;
constexpr uint32_t kBadLimits = 2U;
}  // namespace

RejectReason ChunkReader::checkMaskAndLimits(const ChunkView& v) noexcept {
  // O(D) at inspection. The rows follow in slices (validateRows), one verdict at the end.
  uint32_t bad_mask = 0;
  for (uint32_t j = 0; j < dims_; ++j)
    bad_mask |= static_cast<uint32_t>(v.mask[j] > 1);
  if (bad_mask != 0) return RejectReason::kBadMask;
  // Coordinates that are not executed (mask 0) get unbounded limits for this chunk.
  const uint32_t d = std::min(dims_, kMaxJoints);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (uint32_t j = 0; j < d; ++j) {
    const bool on = limits_.enabled && v.mask[j] != 0;
    lo_[j] = on ? limits_.lower[j] : -kInf;
    hi_[j] = on ? limits_.upper[j] : kInf;
    step_[j] = on ? limits_.max_step[j] : kInf;
  }
  validated_rows_ = 0;
  bad_bits_ = 0;
  return RejectReason::kNone;
}

void ChunkReader::validateRows(uint32_t end) noexcept {
  // Rows [validated_rows_, end) of the candidate: branch-free inner loops (they vectorise).
  // The step check of row i reads row i - 1, which an earlier slice may have judged: the whole
  // range is read under one generation, checked by the caller after each slice.
  end = std::min(end, candidate_.rows);
  const uint32_t begin = validated_rows_;
  if (begin >= end) return;
  uint32_t nonfinite = 0;
  const size_t n0 = static_cast<size_t>(begin) * dims_;
  const size_t n1 = static_cast<size_t>(end) * dims_;
  for (size_t i = n0; i < n1; ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &candidate_.data[i], sizeof bits);
    nonfinite |= static_cast<uint32_t>((bits & 0x7F800000U) == 0x7F800000U);
  }
  uint32_t out = 0;
  if (limits_.enabled) {
    const uint32_t d = std::min(dims_, kMaxJoints);
    for (uint32_t i = begin; i < end; ++i) {
      const float* row = candidate_.data + static_cast<size_t>(i) * dims_;
      for (uint32_t j = 0; j < d; ++j)
        out |= static_cast<uint32_t>(row[j] < lo_[j]) | static_cast<uint32_t>(row[j] > hi_[j]);
    }
    for (uint32_t i = std::max(begin, 1U); i < end; ++i) {
      const float* row = candidate_.data + static_cast<size_t>(i) * dims_;
      const float* prev = row - dims_;
      for (uint32_t j = 0; j < d; ++j)
        out |= static_cast<uint32_t>(std::abs(row[j] - prev[j]) > step_[j]);
    }
  }
  bad_bits_ |= (nonfinite != 0 ? kBadNonFinite : 0U) | (out != 0 ? kBadLimits : 0U);
  validated_rows_ = end;
}

RejectReason ChunkReader::rowVerdict() const noexcept {
  // Same precedence as a whole-chunk scan: non-finite before out-of-limits.
  if ((bad_bits_ & kBadNonFinite) != 0) return RejectReason::kNonFinite;
  if ((bad_bits_ & kBadLimits) != 0) return RejectReason::kOutOfLimits;
  return RejectReason::kNone;
}

bool ChunkReader::deferrable(int64_t k) const noexcept {
  // Adoption may wait while the held chunk covers k and k + 1, the candidate's committed
  // prefix covers k + 2 (so adoption next tick is neither late nor at the prefix's last row),
  // and the candidate's rows k, k + 1 are bit for bit the held chunk's: then the deferral
  // executes exactly what adopting now would. O(D), reads the candidate without trusting it.
  if (candidate_.prefix_len == 0 || !current_.covers(k) || !current_.covers(k + 1)) return false;
  if (k + 2 >= candidate_.start_step + static_cast<int64_t>(candidate_.prefix_len)) return false;
  const auto io = static_cast<size_t>(k - current_.start_step);
  const auto in = static_cast<size_t>(k - candidate_.start_step);
  return std::memcmp(candidate_.data + in * dims_, current_.data + io * dims_,
                     2U * dims_ * sizeof(float)) == 0;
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

PollResult ChunkReader::pollFromRT(int64_t k, uint64_t epoch, int64_t now_ns) noexcept {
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
    copyHeader(*s, v);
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
    if (!leaseValid(v.lease_token, now_ns >= 0 ? now_ns : base::monotonicNs())) {
      return reject(l, RejectReason::kNoLease);
    }
    const RejectReason mask_ok = checkMaskAndLimits(v);
    if (mask_ok != RejectReason::kNone) return reject(l, mask_ok);
    candidate_ = v;
    arrival_k_ = std::max(k, v.start_step);
    rows_per_tick_ = std::max(1U, kValidateValuesPerTick / std::max(1U, dims_));
    pending_ = true;
    seen_latest_ = l;
  }

  // An inspected candidate (new, or waiting): validate its rows, adopt it once it covers k.
  if (candidate_.epoch != epoch) return reject(l, RejectReason::kStaleEpoch);
  // acquire: pairs with a contender's CAS; a lease that changed hands since inspection voids it.
  if (hdr_->lease_token.load(std::memory_order_acquire) != candidate_.lease_token) {
    return reject(l, RejectReason::kNoLease);
  }
  const int64_t cand_end = candidate_.start_step + static_cast<int64_t>(candidate_.rows);
  if (k >= cand_end) return reject(l, RejectReason::kInPast);
  const SlotHeader* cs = seg_->slot(candidate_.slot);
  if (validated_rows_ < candidate_.rows) {
    // A chunk that covers k is needed at once unless deferring it changes nothing executed
    // (deferrable). Then the rest is validated now (bounded by H * D); otherwise one slice per
    // tick, and adoption waits for a tick that validates nothing.
    const bool needed_now = k >= candidate_.start_step && !deferrable(k);
    validateRows(needed_now ? candidate_.rows : validated_rows_ + rows_per_tick_);
    // Seqlock check: the rows we judged are the rows the writer released.
    std::atomic_thread_fence(std::memory_order_acquire);
    if (cs->generation.load(std::memory_order_relaxed) != candidate_.generation) {
      return reject(l, RejectReason::kTorn);
    }
    if (validated_rows_ == candidate_.rows && rowVerdict() != RejectReason::kNone) {
      return reject(l, rowVerdict());
    }
    if (!needed_now) {
      if (result.event == PollResult::Event::kNone) result.event = PollResult::Event::kPending;
      return result;
    }
  } else if (cs->generation.load(std::memory_order_relaxed) != candidate_.generation) {
    // relaxed: only compared; readRowFromRT re-checks it after every row copy. The slot was
    // re-published since its rows were judged (a writer off the protocol): the verdict is void.
    return reject(l, RejectReason::kTorn);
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
  // The delay of its arrival: a deferral for validation only ran identical committed rows.
  result.delay = std::min(arrival_k_, k) - current_.obs_step;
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

void ChunkReader::snapshotFromRT(ReaderSnapshot& out) const noexcept {
  out.held_seq = current_.valid() ? current_.seq : 0;
  out.held_slot = current_.slot;
  out.candidate_seq = pending_ ? candidate_.seq : 0;
  out.candidate_slot = pending_ ? candidate_.slot : kNoSlot;
  out.pending = pending_;
  out.validated_rows = validated_rows_;
  out.bad_bits = bad_bits_;
  out.rows_per_tick = rows_per_tick_;
  out.arrival_k = arrival_k_;
  out.late_reported_seq = late_reported_seq_;
  out.seen_latest = seen_latest_;
}

Result<ChunkView> ChunkReader::viewOf(uint32_t slot) const {
  if (slot >= capacity_) return makeError("chunk reader restore: slot " + std::to_string(slot));
  const SlotHeader* s = seg_->slot(slot);
  ChunkView v;
  // acquire: pairs with the writer's release of the even generation (payload visible).
  v.generation = s->generation.load(std::memory_order_acquire);
  if ((v.generation & 1U) != 0 || s->dims != dims_) {
    return makeError("chunk reader restore: slot " + std::to_string(slot) + " is not a chunk");
  }
  v.slot = slot;
  copyHeader(*s, v);
  v.data = seg_->slotRows(slot);
  v.mask = seg_->slotMask(slot);
  return v;
}

Result<void> ChunkReader::restore(const ReaderSnapshot& s, uint32_t held_slot,
                                  uint32_t candidate_slot) {
  current_ = ChunkView{};
  candidate_ = ChunkView{};
  pending_ = false;
  if (held_slot != kNoSlot) {
    auto v = viewOf(held_slot);
    if (!v) return makeError(v.error());
    current_ = v.value();
  }
  if (candidate_slot != kNoSlot && s.pending) {
    auto v = viewOf(candidate_slot);
    if (!v) return makeError(v.error());
    candidate_ = v.value();
    // The limits of the candidate's mask, then the verdict of the rows judged so far.
    if (checkMaskAndLimits(candidate_) != RejectReason::kNone) {
      return makeError("chunk reader restore: the candidate's mask is invalid");
    }
    pending_ = true;
  }
  validated_rows_ = s.validated_rows;
  bad_bits_ = s.bad_bits;
  rows_per_tick_ = s.rows_per_tick;
  arrival_k_ = s.arrival_k;
  // Only a comparison with the candidate's seq matters; the replay gave it a new one.
  late_reported_seq_ =
      pending_ && s.late_reported_seq == s.candidate_seq ? candidate_.seq : uint64_t{0};
  // Everything published so far (the chunks above) counts as handled.
  seen_latest_ = hdr_->latest.load(std::memory_order_seq_cst);
  hdr_->hazard[0].store(current_.slot, std::memory_order_seq_cst);
  hdr_->hazard[1].store(candidate_.slot, std::memory_order_seq_cst);
  return {};
}

}  // namespace drift::rt
