// Queue micro-benchmarks: the executor-side costs (read a row, poll with nothing new, adopt a
// newly published chunk) and the writer-side publish of a full 40 x 132 chunk.
#include <benchmark/benchmark.h>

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

// Poll + adopt + read one row, as the executor does on the tick a new chunk arrives: the lease
// token and heartbeat check and the whole-chunk validation (mask, finiteness, and with limits
// the joint-limit and row-step checks) included. The "publication" is a flip of `latest`
// between two complete slots the reader does not hold (a few ns of writer work inside the
// timing), so that the reader's adoption path is timed without the writer's O(H*D) copy.
void adoptAndReadRow(benchmark::State& st, uint32_t h, uint32_t d, bool limits) {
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
  int flip = 0;
  for (auto _ : st) {
    ++seq;
    const uint32_t s = slots[flip];
    flip ^= 1;
    seg->slot(s)->seq = seq;
    seg->header()->latest.store((seq << 8) | s, std::memory_order_seq_cst);
    if ((seq & 0xFFFF) == 0) (void)w->heartbeat();  // the lease stays fresh
    const PollResult p = r.pollFromRT(0, e);
    benchmark::DoNotOptimize(p);
    benchmark::DoNotOptimize(r.readRowFromRT(0, out.data()));
  }
  if (r.current().seq != seq) st.SkipWithError("did not adopt every chunk");
}
void BM_AdoptAndReadRow(benchmark::State& st) {
  adoptAndReadRow(st, kH, kD, false);
}
BENCHMARK(BM_AdoptAndReadRow);
// A 7-joint arm, H = 40, with the joint-limit checks: the executor's case on a real robot.
void BM_AdoptAndReadRow_7Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 7, true);
}
BENCHMARK(BM_AdoptAndReadRow_7Joints);
// 40 x 64 with limits (kMaxJoints, a humanoid).
void BM_AdoptAndReadRow_64Joints(benchmark::State& st) {
  adoptAndReadRow(st, kH, 64, true);
}
BENCHMARK(BM_AdoptAndReadRow_64Joints);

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
