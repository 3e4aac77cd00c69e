// Benchmarks of the DrifOv head (full size, weights from DRIFT_HEAD_BENCH_DIR) and of the
// single-precision GEMM rate of this machine measured with the same Eigen kernels and the
// same pinned pool. Run through tests/bench/head/run_head_bench.py, which generates the
// weights and runs the PyTorch reference side by side.
//
// Environment: DRIFT_HEAD_BENCH_DIR (head.safetensors, stats.json), DRIFT_HEAD_BENCH_THREADS
// (default 2), DRIFT_HEAD_BENCH_CPUS (comma list, default none), DRIFT_HEAD_BENCH_L and
// DRIFT_HEAD_BENCH_OFFSET (default 10 and 4), DRIFT_HEAD_BENCH_IMAGE/TEXT (256, 64).
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include <malloc.h>
#include <unistd.h>
#include <string>
#include <vector>

#include "policy/head/drifov_head.hpp"
#include "policy/head/layers.hpp"
#include "policy/head/thread_pool.hpp"

namespace drift::policy {
namespace {

int envInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atoi(v) : fallback;
}

std::vector<int> envCpus() {
  std::vector<int> cpus;
  const char* v = std::getenv("DRIFT_HEAD_BENCH_CPUS");
  if (v == nullptr) return cpus;
  std::string s(v);
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t comma = s.find(',', pos);
    cpus.push_back(std::atoi(s.substr(pos, comma - pos).c_str()));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return cpus;
}

struct BenchHead {
  std::unique_ptr<DrifOvHead> head;
  std::string error;
  std::vector<float> vl, state, prefix, out;
  std::vector<std::uint8_t> is_image, valid;
  int L = 0, offset = 0;

  HeadRequest request(std::uint64_t seq) const {
    HeadRequest r;
    r.vl_tokens = vl;
    r.is_image = is_image;
    r.token_valid = valid;
    r.feature_seq = seq;
    r.state = state;
    r.prefix = prefix;
    r.prefix_len = L;
    r.offset = offset;
    return r;
  }
};

BenchHead loadBenchHead(WeightType dtype) {
  {
    BenchHead h;
    const char* dir = std::getenv("DRIFT_HEAD_BENCH_DIR");
    if (dir == nullptr) {
      h.error = "set DRIFT_HEAD_BENCH_DIR (run tests/bench/head/run_head_bench.py)";
      return h;
    }
    HeadLoadOptions o;
    o.weights_path = std::string(dir) + "/head.safetensors";
    o.stats_path = std::string(dir) + "/stats.json";
    o.threads = envInt("DRIFT_HEAD_BENCH_THREADS", 2);
    o.cpus = envCpus();
    o.dtype = dtype;
    auto loaded = DrifOvHead::load(o);
    if (!loaded) {
      h.error = loaded.error();
      return h;
    }
    h.head = std::make_unique<DrifOvHead>(std::move(loaded.value()));
    const HeadDims& d = h.head->dims();
    const int n_img = envInt("DRIFT_HEAD_BENCH_IMAGE", 256);
    const int n_txt = envInt("DRIFT_HEAD_BENCH_TEXT", 64);
    h.L = envInt("DRIFT_HEAD_BENCH_L", 10);
    h.offset = envInt("DRIFT_HEAD_BENCH_OFFSET", 4);
    std::mt19937 rng(7);
    std::normal_distribution<float> nd(0.0f, 1.0f);
    const auto S = static_cast<std::size_t>(n_img + n_txt);
    h.vl.resize(S * static_cast<std::size_t>(d.vl_dim));
    for (float& v : h.vl)
      v = nd(rng);
    h.is_image.assign(S, 0);
    for (std::size_t i = 0; i < static_cast<std::size_t>(n_img); ++i)
      h.is_image[i] = 1;
    h.valid.assign(S, 1);
    h.state.resize(static_cast<std::size_t>(d.state_dim));
    for (float& v : h.state)
      v = 0.5f * nd(rng);
    h.prefix.resize(static_cast<std::size_t>(h.L * d.action_dim));
    for (float& v : h.prefix)
      v = 0.5f * nd(rng);
    h.out.resize(static_cast<std::size_t>(d.horizon * d.action_dim));
    return h;
  }
}

// Loaded on first use, so that a filtered run loads only the heads it times.
BenchHead& benchHead(WeightType dtype) {
  if (dtype == WeightType::kBf16) {
    static BenchHead bf16 = loadBenchHead(WeightType::kBf16);
    return bf16;
  }
  static BenchHead f32 = loadBenchHead(WeightType::kF32);
  return f32;
}

// A new feature frame on every call: memory projection and all K/V are recomputed.
void newFeatures(benchmark::State& state, WeightType dtype) {
  BenchHead& b = benchHead(dtype);
  if (!b.head) {
    state.SkipWithError(b.error.c_str());
    return;
  }
  std::uint64_t seq = 1000;
  (void)b.head->predict(b.request(seq), b.out);  // warm-up outside the timing
  for (auto _ : state) {
    const HeadStatus s = b.head->predict(b.request(++seq), b.out);
    if (s != HeadStatus::kOk) state.SkipWithError(headStatusMessage(s));
    benchmark::DoNotOptimize(b.out.data());
  }
}

// The same feature frame (cached memory K/V): the steady state between backbone frames.
void cachedFeatures(benchmark::State& state, WeightType dtype) {
  BenchHead& b = benchHead(dtype);
  if (!b.head) {
    state.SkipWithError(b.error.c_str());
    return;
  }
  (void)b.head->predict(b.request(1), b.out);
  for (auto _ : state) {
    const HeadStatus s = b.head->predict(b.request(1), b.out);
    if (s != HeadStatus::kOk) state.SkipWithError(headStatusMessage(s));
    benchmark::DoNotOptimize(b.out.data());
  }
}

void BM_HeadNewFeatures(benchmark::State& state) {
  newFeatures(state, WeightType::kF32);
}
void BM_HeadCachedFeatures(benchmark::State& state) {
  cachedFeatures(state, WeightType::kF32);
}
// The same head with `dtype: bf16` (VDPBF16PS where the CPU has it, see weight_type.hpp).
void BM_HeadNewFeaturesBf16(benchmark::State& state) {
  newFeatures(state, WeightType::kBf16);
}
void BM_HeadCachedFeaturesBf16(benchmark::State& state) {
  cachedFeatures(state, WeightType::kBf16);
}

std::size_t residentBytes() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<std::size_t>(resident) * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

// Start to ready: DrifOvHead::load() (read and check the file, pack the weights, size the
// buffers, start the workers) plus the first predict(); and the process's resident memory
// that the loaded head adds, against the bytes of its linear weights. Arg: 0 f32, 1 bf16.
void BM_HeadLoad(benchmark::State& state) {
  const char* dir = std::getenv("DRIFT_HEAD_BENCH_DIR");
  if (dir == nullptr) {
    state.SkipWithError("set DRIFT_HEAD_BENCH_DIR (run tests/bench/head/run_head_bench.py)");
    return;
  }
  HeadLoadOptions o;
  o.weights_path = std::string(dir) + "/head.safetensors";
  o.stats_path = std::string(dir) + "/stats.json";
  o.threads = envInt("DRIFT_HEAD_BENCH_THREADS", 2);
  o.cpus = envCpus();
  o.max_vl_tokens = envInt("DRIFT_HEAD_BENCH_IMAGE", 256) + envInt("DRIFT_HEAD_BENCH_TEXT", 64);
  o.dtype = state.range(0) == 1 ? WeightType::kBf16 : WeightType::kF32;
  double weights = 0.0, added = 0.0;
  for (auto _ : state) {
    malloc_trim(0);  // what an earlier head left in the heap must not count as ours
    const std::size_t before = residentBytes();
    auto head = DrifOvHead::load(o);
    if (!head) {
      state.SkipWithError(head.error().c_str());
      return;
    }
    const HeadDims& d = head->dims();
    std::vector<float> vl(static_cast<std::size_t>(d.vl_dim), 0.5f),
        st(static_cast<std::size_t>(d.state_dim), 0.0f),
        out(static_cast<std::size_t>(d.horizon * d.action_dim));
    const std::vector<std::uint8_t> img{1}, valid{1};
    HeadRequest r;
    r.vl_tokens = vl;
    r.is_image = img;
    r.token_valid = valid;
    r.state = st;
    if (head->predict(r, out) != HeadStatus::kOk) state.SkipWithError("first predict failed");
    weights = static_cast<double>(d.weight_bytes);
    added = static_cast<double>(residentBytes()) - static_cast<double>(before);
  }
  state.counters["weights_MB"] = weights * 1e-6;
  state.counters["resident_MB"] = added * 1e-6;
  state.counters["resident_per_weight"] = added / weights;
}

// Y[m, n] = W[m, k] X[k, n] on the head's pool, split by rows exactly as the head's linear
// layers are. Args: m, k, n, kernel (0: Eigen's GEMM, 1: the head's packed kernel, 2: the
// packed kernel on bf16 weights, VDPBF16PS where the CPU has it).
void BM_Gemm(benchmark::State& state) {
  const auto m = static_cast<Eigen::Index>(state.range(0));
  const auto k = static_cast<Eigen::Index>(state.range(1));
  const auto n = static_cast<Eigen::Index>(state.range(2));
  auto pool = ThreadPool::create(envInt("DRIFT_HEAD_BENCH_THREADS", 2), envCpus());
  if (!pool) {
    state.SkipWithError(pool.error().c_str());
    return;
  }
  LinearWeights l;
  l.w = Mat::Random(m, k);
  l.b = Vec::Zero(m);
  if (state.range(3) == 1) l.pack();
  if (state.range(3) == 2) l.pack(WeightType::kBf16);
  Mat x = Mat::Random(k, n);
  Mat y = Mat::Zero(m, n);
  std::vector<Vec> scratch(static_cast<std::size_t>((*pool)->size()),
                           Vec::Zero(packedScratchSize(k, n)));
  auto op = [&](int i, int c) noexcept {
    linearRows(l, x, y, Activation::kNone, false, i, c,
               scratch[static_cast<std::size_t>(i)].data());
  };
  (*pool)->forEach(op);
  for (auto _ : state) {
    (*pool)->forEach(op);
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["GFLOPS"] = benchmark::Counter(2.0 * static_cast<double>(m * k * n) * 1e-9,
                                                benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_HeadNewFeatures)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_HeadCachedFeatures)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_HeadNewFeaturesBf16)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_HeadCachedFeaturesBf16)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_HeadLoad)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Gemm)
    ->ArgsProduct({{4096}, {1024}, {41}, {0, 1, 2}})  // FFN up-projection of the 41 tokens
    ->ArgsProduct({{1024}, {4096}, {41}, {0, 1, 2}})  // FFN down-projection
    ->ArgsProduct({{3072}, {1024}, {41}, {0, 1, 2}})  // fused self-attention QKV
    ->ArgsProduct({{1024}, {1024}, {1024}, {0, 1}})   // square GEMM
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace drift::policy

BENCHMARK_MAIN();
