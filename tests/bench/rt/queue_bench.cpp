// Queue micro-benchmarks: the executor-side costs (read a row, poll with nothing new, adopt a
// newly published chunk) and the writer-side publish of a full 40 x 132 chunk.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <vector>

#include "hal/sim/sim_robot.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/executor.hpp"

namespace drift::rt {
namespace {

constexpr uint32_t kH = 40;
constexpr uint32_t kD = 132;

SegmentSpec spec() {
  SegmentSpec s;
  s.horizon = kH;
  s.dims = kD;
  s.capacity = 4;
  s.joints = 0;
  return s;
}

std::vector<float> rows() {
  std::vector<float> v(kH * kD);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = static_cast<float>(i % 977) * 1e-3f;
  return v;
}

void BM_ReadRow(benchmark::State& st) {
  auto seg = ShmSegment::createAnonymous(spec());
  auto w = ChunkWriter::attach(*seg);
  ChunkMeta m;
  (void)w->publish(m, rows(), kH, {});
  ChunkReader r(*seg, config::LateChunkPolicy::kAccept);
  (void)r.pollFromRT(0, seg->header()->epoch.load());
  float out[kD];
  int64_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(r.readRowFromRT(k, out));
    benchmark::DoNotOptimize(out);
    k = (k + 1) % kH;
  }
}
BENCHMARK(BM_ReadRow);

void BM_PollNothingNew(benchmark::State& st) {
  auto seg = ShmSegment::createAnonymous(spec());
  auto w = ChunkWriter::attach(*seg);
  ChunkMeta m;
  (void)w->publish(m, rows(), kH, {});
  ChunkReader r(*seg, config::LateChunkPolicy::kAccept);
  const uint64_t e = seg->header()->epoch.load();
  (void)r.pollFromRT(0, e);
  for (auto _ : st)
    benchmark::DoNotOptimize(r.pollFromRT(1, e));
}
BENCHMARK(BM_PollNothingNew);

// Poll + adopt + read one row, as the executor does on the tick a new chunk is adopted: the
// lease token and heartbeat check included. The "publication" is a flip of `latest` between
// two complete slots the reader does not hold (a few ns of writer work), so that the reader's
// path is timed without the writer's O(H*D) copy.
//  * kAtOnce: the chunk is needed on the tick it arrives (nothing held covers k), so the tick
//    also validates all H x D values (mask, finiteness, with limits the joint-limit and
//    row-step checks): the bounded worst case.
//  * kPrevalidated: the chunk was published ahead of its start step and validated on the
//    ticks before (one slice per tick, untimed); the adoption tick is timed alone (manual
//    timing: it includes one steady_clock read, ~20 ns).
//  * kSlice: one of those validation ticks (kValidateValuesPerTick values at most).
enum class Mode { kAtOnce, kPrevalidated, kSlice };

void adoptAndReadRow(benchmark::State& st, uint32_t h, uint32_t d, bool limits, Mode mode) {
  SegmentSpec sp = spec();
  sp.horizon = h;
  sp.dims = d;
  auto seg = ShmSegment::createAnonymous(sp);
  auto w = ChunkWriter::attach(*seg);
  ChunkMeta m;
  std::vector<float> v(static_cast<size_t>(h) * d);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = static_cast<float>(i % 977) * 1e-4f;
  const PublishResult a = w->publish(m, v, h, {});
  const PublishResult b = w->publish(m, v, h, {});
  ReaderOptions opt;
  opt.limits.enabled = limits;
  for (uint32_t j = 0; j < kMaxJoints; ++j) {
    opt.limits.lower[j] = -10.0f;
    opt.limits.upper[j] = 10.0f;
    opt.limits.max_step[j] = 1.0f;
  }
  ChunkReader r(*seg, opt);
  const uint64_t e = seg->header()->epoch.load();
  uint64_t seq = b.seq;
  uint32_t slots[2] = {a.slot, b.slot};
  std::vector<float> out(d);
  const uint32_t rows_per_tick = std::max(1U, kValidateValuesPerTick / d);
  const int64_t slices = (h + rows_per_tick - 1) / rows_per_tick;
  int flip = 0;
  int64_t k = 0;
  for (auto _ : st) {
    ++seq;
    const uint32_t s = slots[flip];
    flip ^= 1;
    seg->slot(s)->seq = seq;
    if (mode == Mode::kAtOnce) {
      seg->header()->latest.store((seq << 8) | s, std::memory_order_seq_cst);
      if ((seq & 0xFFFF) == 0) (void)w->heartbeat();  // the lease stays fresh
      r.dropFromRT();
      const PollResult p = r.pollFromRT(0, e);
      benchmark::DoNotOptimize(p);
      benchmark::DoNotOptimize(r.readRowFromRT(0, out.data()));
      continue;
    }
    // Starts `slices + 1` steps ahead; the held chunk is dropped so nothing defers.
    seg->slot(s)->start_step = k + slices + 1;
    seg->header()->latest.store((seq << 8) | s, std::memory_order_seq_cst);
    if ((seq & 0xFF) == 0) (void)w->heartbeat();
    r.dropFromRT();
    for (int64_t i = 0; i < slices; ++i) {
      if (mode == Mode::kSlice && i == slices - 1) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(r.pollFromRT(k++, e));
        const auto t1 = std::chrono::steady_clock::now();
        st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
      } else {
        benchmark::DoNotOptimize(r.pollFromRT(k++, e));
      }
    }
    benchmark::DoNotOptimize(r.pollFromRT(k++, e));  // waiting for its start step
    const auto t0 = std::chrono::steady_clock::now();
    const PollResult p = r.pollFromRT(k, e);
    benchmark::DoNotOptimize(p);
    benchmark::DoNotOptimize(r.readRowFromRT(k, out.data()));
    const auto t1 = std::chrono::steady_clock::now();
    if (mode == Mode::kPrevalidated) {
      st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
    }
    ++k;
  }
  if (r.current().seq != seq) st.SkipWithError("did not adopt every chunk");
}
// 40 x 132, no joint limits (token + mask + finiteness).
void BM_AdoptAtOnce(benchmark::State& st) {
  adoptAndReadRow(st, kH, kD, false, Mode::kAtOnce);
}
BENCHMARK(BM_AdoptAtOnce);
void BM_AdoptPrevalidated(benchmark::State& st) {
  adoptAndReadRow(st, kH, kD, false, Mode::kPrevalidated);
}
BENCHMARK(BM_AdoptPrevalidated)->UseManualTime();
void BM_ValidationSlice(benchmark::State& st) {
  adoptAndReadRow(st, kH, kD, false, Mode::kSlice);
}
BENCHMARK(BM_ValidationSlice)->UseManualTime();
// A 7-joint arm, H = 40, with the joint-limit checks: the executor's case on a real robot.
void BM_AdoptAtOnce_7Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 7, true, Mode::kAtOnce);
}
BENCHMARK(BM_AdoptAtOnce_7Joints);
void BM_AdoptPrevalidated_7Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 7, true, Mode::kPrevalidated);
}
BENCHMARK(BM_AdoptPrevalidated_7Joints)->UseManualTime();
// 40 x 64 with limits (kMaxJoints, a humanoid).
void BM_AdoptAtOnce_64Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 64, true, Mode::kAtOnce);
}
BENCHMARK(BM_AdoptAtOnce_64Joints);
void BM_AdoptPrevalidated_64Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 64, true, Mode::kPrevalidated);
}
BENCHMARK(BM_AdoptPrevalidated_64Joints)->UseManualTime();

void BM_Publish40x132(benchmark::State& st) {
  auto seg = ShmSegment::createAnonymous(spec());
  auto w = ChunkWriter::attach(*seg);
  const auto v = rows();
  ChunkMeta m;
  for (auto _ : st)
    benchmark::DoNotOptimize(w->publish(m, v, kH, {}));
  st.SetBytesProcessed(static_cast<int64_t>(st.iterations()) * kH * kD * 4);
}
BENCHMARK(BM_Publish40x132);

}  // namespace
}  // namespace drift::rt

BENCHMARK_MAIN();
