// The recorder's cost on the RT thread: one executor tick (sim HAL, 3 joints, a new chunk every
// 10 ticks) without an observer, with the recorder attached but no episode open, and while
// recording (the writer thread drains the rings meanwhile, as in driftd).
//   build/tests/bench/record/drift_record_bench --benchmark_repetitions=5
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "hal/sim/sim_robot.hpp"
#include "record/recorder.hpp"
#include "rt/executor.hpp"
#include "tests/support/test_config.hpp"

namespace {

using namespace drift;

enum class Mode { kNone, kAttached, kRecording };

void tickBench(benchmark::State& state, Mode mode) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("drift-record-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::string yaml = test::smallConfigYaml();
  yaml.replace(yaml.find("/drift-test"), 11, test::uniqueShmName("recbench"));
  yaml += "recording: {enabled: true, dir: " + (dir / "rec").string() + ", ring_ticks: 65536}\n";
  const std::string path = (dir / "c.yaml").string();
  std::ofstream(path) << yaml;
  auto cfg = config::loadConfig(path).value();
  auto seg = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg)).value();
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  (void)sim.configure();
  (void)sim.activate();
  auto rec = record::Recorder::create(cfg, seg).value();
  rt::Executor exec(cfg, sim, seg);
  if (mode != Mode::kNone) exec.attachObserver(rec.get());
  (void)exec.activate();
  auto writer = rt::ChunkWriter::attach(seg).value();
  if (mode == Mode::kRecording) (void)rec->start("bench");
  std::vector<float> rows(16 * 3, 0.0f);
  uint64_t tick = 0;
  for (auto _ : state) {
    if (tick % 10 == 0) {
      state.PauseTiming();
      rt::ChunkMeta m;
      m.start_step = static_cast<int64_t>(tick / cfg.rates.ticks_per_step) + 1;
      m.obs_step = m.start_step - 1;
      for (size_t i = 0; i < rows.size(); ++i)
        rows[i] = static_cast<float>(0.001 * static_cast<double>(i + tick % 97));
      (void)writer.publish(m, rows, 16, {});
      state.ResumeTiming();
    }
    exec.tickFromRT(tick, 0, 0);
    exec.noteTimingFromRT(0);
    ++tick;
  }
  if (mode == Mode::kRecording) {
    (void)rec->stop("bench");
    state.counters["dropped_ticks"] = static_cast<double>(rec->status().dropped_ticks);
  }
  rec.reset();
  std::filesystem::remove_all(dir);
}

void BM_Tick_NoObserver(benchmark::State& s) {
  tickBench(s, Mode::kNone);
}
void BM_Tick_RecorderIdle(benchmark::State& s) {
  tickBench(s, Mode::kAttached);
}
void BM_Tick_Recording(benchmark::State& s) {
  tickBench(s, Mode::kRecording);
}
BENCHMARK(BM_Tick_NoObserver)->Iterations(20000);
BENCHMARK(BM_Tick_RecorderIdle)->Iterations(20000);
BENCHMARK(BM_Tick_Recording)->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
