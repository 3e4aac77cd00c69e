// Latency of the built-in vision encoder (models/vision-demo/encoder.safetensors: 224 x 224,
// patch 16, d = 128, 2 blocks) per encode() call, for 1 and 2 cameras; and of the text path
// alone (what an instruction change costs). Run through tests/bench/encoder/run_encoder_bench.py
// for the side-by-side PyTorch timing.
//
// Environment: DRIFT_ENCODER_BENCH_MODEL (default: the demo encoder of this source tree),
// DRIFT_ENCODER_BENCH_THREADS (default 1).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {
namespace {

std::string modelPath() {
  const char* v = std::getenv("DRIFT_ENCODER_BENCH_MODEL");
  return v != nullptr ? v : DRIFT_ENCODER_BENCH_DEFAULT_MODEL;
}

int threads() {
  const char* v = std::getenv("DRIFT_ENCODER_BENCH_THREADS");
  return v != nullptr ? std::atoi(v) : 1;
}

struct Bench {
  std::unique_ptr<VisionEncoder> enc;
  std::string error;
  std::vector<std::vector<float>> frames;
  std::vector<std::int32_t> ids;
  std::vector<float> tokens;
  std::vector<std::uint8_t> is_image, valid;

  Bench() {
    auto e = VisionEncoder::load(modelPath(), 2, threads());
    if (!e) {
      error = e.error();
      return;
    }
    enc = std::make_unique<VisionEncoder>(std::move(*e));
    const auto s = static_cast<std::size_t>(enc->dims().image_size);
    std::vector<std::uint8_t> rgb(3 * s * s);
    for (int c = 0; c < 2; ++c) {
      for (std::size_t i = 0; i < rgb.size(); ++i)
        rgb[i] = static_cast<std::uint8_t>((i * 131 + static_cast<std::size_t>(c) * 17) % 251);
      frames.emplace_back(3 * s * s);
      (void)enc->preprocessRgb8(rgb, frames.back());
    }
    ids = enc->tokenize("pick up the red cube and place it in the bowl");
    const auto S = static_cast<std::size_t>(enc->outputTokens(2));
    tokens.resize(S * static_cast<std::size_t>(enc->dims().vl_dim));
    is_image.resize(S);
    valid.resize(S);
  }
};

Bench& bench() {
  static Bench b;
  return b;
}

void BM_Encode(benchmark::State& state) {
  Bench& b = bench();
  if (!b.enc) {
    state.SkipWithError(b.error.c_str());
    return;
  }
  const int cams = static_cast<int>(state.range(0));
  std::vector<std::span<const float>> imgs;
  for (int c = 0; c < cams; ++c)
    imgs.emplace_back(b.frames[static_cast<std::size_t>(c)]);
  const auto S = static_cast<std::size_t>(b.enc->outputTokens(cams));
  const auto vl = static_cast<std::size_t>(b.enc->dims().vl_dim);
  std::span<float> t = std::span(b.tokens).first(S * vl);
  std::span<std::uint8_t> im = std::span(b.is_image).first(S), va = std::span(b.valid).first(S);
  for (auto _ : state) {
    const EncoderStatus st = b.enc->encode(imgs, b.ids, t, im, va);
    if (st != EncoderStatus::kOk) {
      state.SkipWithError(encoderStatusMessage(st));
      break;
    }
    benchmark::DoNotOptimize(b.tokens.data());
    benchmark::ClobberMemory();
  }
  state.counters["threads"] = threads();
}
BENCHMARK(BM_Encode)
    ->ArgName("cameras")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TokenizeAndEncodeText(benchmark::State& state) {
  Bench& b = bench();
  if (!b.enc) {
    state.SkipWithError(b.error.c_str());
    return;
  }
  const auto T = static_cast<std::size_t>(b.enc->dims().max_text_tokens);
  const auto vl = static_cast<std::size_t>(b.enc->dims().vl_dim);
  std::vector<std::int32_t> ids(T);
  for (auto _ : state) {
    const int n = b.enc->tokenize("Pick up the red cube and place it in the bowl", ids);
    (void)b.enc->encodeText(std::span(ids).first(static_cast<std::size_t>(n)),
                            std::span(b.tokens).first(T * vl), std::span(b.is_image).first(T),
                            std::span(b.valid).first(T));
    benchmark::DoNotOptimize(b.tokens.data());
  }
}
BENCHMARK(BM_TokenizeAndEncodeText)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace drift::vision

BENCHMARK_MAIN();
