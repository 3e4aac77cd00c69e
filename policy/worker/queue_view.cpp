#include "policy/worker/queue_view.hpp"

#include <algorithm>
#include <atomic>
#include <cstring>

namespace drift::policy {

QueueView::QueueView(const rt::ShmSegment& seg, uint32_t horizon, uint32_t dims)
    : seg_(seg), h_(horizon), d_(dims) {
  adopted_.data.resize(static_cast<size_t>(horizon) * dims);
  candidate_.data.resize(static_cast<size_t>(horizon) * dims);
}

void QueueView::clear() {
  adopted_.valid = false;
  candidate_.valid = false;
  pending_.active = false;
  candidate_seq_ = 0;
}

void QueueView::notePublished(uint64_t seq, int64_t start, uint32_t rows) {
  pending_.active = true;
  pending_.seq = seq;
  pending_.start = start;
  pending_.rows = rows;
  const rt::TelemetryBlock* t = seg_.telemetry();
  for (uint32_t i = 0; i < rt::kRejectReasons; ++i)
    pending_.rejected[i] = t->rejected[i].load(std::memory_order_relaxed);
  // A newer chunk supersedes the executor's candidate.
  candidate_.valid = false;
  candidate_seq_ = 0;
}

bool QueueView::readSlot(uint32_t slot, uint64_t seq, QueueChunk& out) const {
  if (slot >= seg_.capacity()) return false;
  const rt::SlotHeader* s = seg_.slot(slot);
  // acquire: pairs with the writer's release of the even generation (our own earlier publish).
  const uint64_t g = s->generation.load(std::memory_order_acquire);
  if ((g & 1U) != 0 || s->seq != seq || s->rows == 0 || s->rows > h_) return false;
  out.seq = seq;
  out.start = s->start_step;
  out.rows = s->rows;
  std::memcpy(out.data.data(), seg_.slotRows(slot), static_cast<size_t>(out.rows) * d_ * 4);
  // Seqlock check: the copy happens-before this re-load.
  std::atomic_thread_fence(std::memory_order_acquire);
  out.valid = s->generation.load(std::memory_order_relaxed) == g;
  return out.valid;
}

void QueueView::refresh(uint64_t adopted_seen) {
  const rt::SegmentHeader* h = seg_.header();
  const rt::TelemetryBlock* t = seg_.telemetry();
  // current_seq and hazard[0] are two words: retry when an adoption falls between the loads.
  adopted_.valid = false;
  for (int attempt = 0; attempt < 4 && !adopted_.valid; ++attempt) {
    const uint64_t seq = t->current_seq.load(std::memory_order_relaxed);
    if (seq == 0) break;
    // seq_cst: the same order the executor's hazard stores use.
    const uint32_t slot = h->hazard[0].load(std::memory_order_seq_cst);
    if (slot == rt::kNoSlot) break;
    readSlot(slot, seq, adopted_);
  }
  const uint64_t latest = h->latest.load(std::memory_order_seq_cst);
  if (pending_.active) {
    const bool adopted =
        adopted_seen >= pending_.seq || (adopted_.valid && adopted_.seq >= pending_.seq);
    bool late = false;
    bool refused = false;
    for (uint32_t i = 1; i < rt::kRejectReasons; ++i) {
      const uint64_t now = t->rejected[i].load(std::memory_order_relaxed);
      if (now == pending_.rejected[i]) continue;
      if (i == static_cast<uint32_t>(rt::RejectReason::kLate)) {
        late = true;
      } else if (i != static_cast<uint32_t>(rt::RejectReason::kSuperseded)) {
        refused = true;
      }
    }
    const bool expired = t->current_step.load(std::memory_order_relaxed) >=
                         pending_.start + static_cast<int64_t>(pending_.rows);
    if (adopted || refused || expired) {
      pending_.active = false;
    } else if (late) {
      pending_.active = false;
      candidate_seq_ = pending_.seq;  // runs once the adopted chunk ends
    }
  }
  if (candidate_seq_ != 0) {
    const bool gone =
        (adopted_.valid && adopted_.seq >= candidate_seq_) || (latest >> 8) != candidate_seq_;
    if (gone) {
      candidate_seq_ = 0;
      candidate_.valid = false;
    } else if (!candidate_.valid || candidate_.seq != candidate_seq_) {
      if (!readSlot(static_cast<uint32_t>(latest & 0xFFU), candidate_seq_, candidate_)) {
        candidate_.valid = false;
      }
    }
  }
}

bool QueueView::willRun(int64_t step, const float** row) const {
  const QueueChunk* c = nullptr;
  if (adopted_.covers(step)) {
    c = &adopted_;
  } else if (candidate_.covers(step)) {
    c = &candidate_;
  } else if (candidate_.valid && step >= candidate_.start) {
    c = &candidate_;
  } else if (adopted_.valid) {
    c = &adopted_;
  }
  if (c == nullptr) return false;
  const int64_t i = std::clamp<int64_t>(step - c->start, 0, static_cast<int64_t>(c->rows) - 1);
  *row = c->data.data() + static_cast<size_t>(i) * d_;
  return true;
}

int64_t QueueView::end() const {
  int64_t e = 0;
  if (adopted_.valid) e = adopted_.end();
  if (candidate_.valid) e = std::max(e, candidate_.end());
  return e;
}

}  // namespace drift::policy
