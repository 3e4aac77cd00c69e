#pragma once
// QueueView: what the executor will run, read back from the chunk queue by its writer. The
// committed prefix of the next request is built from it — never from the writer's memory of
// what it published, which differs whenever the executor refused, superseded or postponed a
// chunk (late_chunk: reject).
//
//   adopted    the chunk being executed: telemetry current_seq, rows from slot hazard[0]
//   candidate  our newest chunk if the executor still holds it as a candidate (a late chunk
//              under late_chunk: reject runs once the adopted one ends): rows from `latest`
//   pending    our newest chunk before the executor has decided about it
//
// Reading slots is safe for the writer thread itself: it writes no slot while it reads, the
// executor never writes slots, and each copy is checked against the slot's generation and seq.
//
// Thread contract: the writer's thread only.

#include <array>
#include <cstdint>
#include <vector>

#include "rt/shm_segment.hpp"

namespace drift::policy {

struct QueueChunk {
  bool valid = false;
  uint64_t seq = 0;
  int64_t start = 0;
  uint32_t rows = 0;
  std::vector<float> data;  // [rows, D]
  int64_t end() const { return start + static_cast<int64_t>(rows); }
  bool covers(int64_t k) const { return valid && k >= start && k < end(); }
};

class QueueView {
 public:
  QueueView(const rt::ShmSegment& seg, uint32_t horizon, uint32_t dims);

  // After a successful publish of `seq` covering [start, start + rows).
  void notePublished(uint64_t seq, int64_t start, uint32_t rows);
  // Re-reads the executor's side (adopted chunk, counters, candidate). `adopted_seen`: the
  // highest seq the adoption log has shown since the last call (0 = none).
  void refresh(uint64_t adopted_seen);
  void clear();

  // The executor has not yet adopted or refused our newest chunk.
  bool pending() const { return pending_.active; }
  const QueueChunk& adopted() const { return adopted_; }
  const QueueChunk& candidate() const { return candidate_; }
  // The row that will execute at `step`, or the last one that will (held): adopted, then the
  // candidate where the adopted one has ended. False if nothing will run.
  bool willRun(int64_t step, const float** row) const;
  // Last step + 1 covered by what will run (adopted or candidate); 0 = nothing.
  int64_t end() const;

 private:
  bool readSlot(uint32_t slot, uint64_t seq, QueueChunk& out) const;

  const rt::ShmSegment& seg_;
  uint32_t h_;
  uint32_t d_;
  QueueChunk adopted_;
  QueueChunk candidate_;
  struct Pending {
    bool active = false;
    uint64_t seq = 0;
    int64_t start = 0;
    uint32_t rows = 0;
    std::array<uint64_t, rt::kRejectReasons> rejected{};  // executor counters at publish
  } pending_;
  uint64_t candidate_seq_ = 0;  // a late chunk the executor keeps as its candidate
};

}  // namespace drift::policy
