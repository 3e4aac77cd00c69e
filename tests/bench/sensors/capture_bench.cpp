// Camera capture costs per frame (issue 8): MJPG decode alone, decode + preprocess, and
// preprocess alone, at 224x224 (letterbox) and 640x480 outputs, from a 640x480 MJPG AVI
// written at startup with cv::VideoWriter. The frames are the test pattern plus Gaussian
// noise so that the JPEG size per frame is in the range of a real camera's (the mean frame
// size in the file is printed as the counter jpeg_bytes).
//
//   build-sensors/tests/bench/sensors/drift_capture_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>
#include <stdlib.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "vision/sensors/opencv_source.hpp"
#include "vision/sensors/pattern_source.hpp"
#include "vision/sensors/preprocess.hpp"

namespace {

using namespace drift::vision;  // NOLINT(google-build-using-namespace)

constexpr int kSrcW = 640;
constexpr int kSrcH = 480;
constexpr int kFrames = 90;
std::string g_video;      // path of the generated AVI
double g_jpeg_bytes = 0;  // mean encoded size of a frame

cv::Mat makeFrame(int i) {
  cv::Mat img;
  drawTestPattern(img, kSrcW, kSrcH, static_cast<uint64_t>(i));
  cv::Mat noise(kSrcH, kSrcW, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(12));
  cv::Mat out;
  cv::add(img, noise, out, cv::noArray(), CV_8UC3);
  return out;
}

bool writeVideo(const std::string& path) {
  {
    cv::VideoWriter wr(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                       cv::Size(kSrcW, kSrcH));
    if (!wr.isOpened()) return false;
    for (int i = 0; i < kFrames; ++i)
      wr.write(makeFrame(i));
  }
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(path, ec);
  if (ec) return false;
  g_jpeg_bytes = static_cast<double>(bytes) / kFrames;  // container overhead included
  return true;
}

CameraConfig fileCamera() {
  CameraConfig c;
  c.name = "bench";
  c.source.type = SourceType::kFile;
  c.source.path = g_video;
  return c;
}

PreprocessConfig outCfg(int w, int h) {
  PreprocessConfig p;
  p.width = w;
  p.height = h;
  p.resize = ResizeMode::kLetterbox;
  return p;
}

// Grabs the next frame, reopening at the end of the file outside the timed region.
void nextFrame(benchmark::State& st, OpenCvSource& src, cv::Mat& bgr) {
  if (src.grab(bgr) == GrabStatus::kOk) return;
  st.PauseTiming();
  if (!src.open().ok() || src.grab(bgr) != GrabStatus::kOk) st.SkipWithError("cannot reopen");
  st.ResumeTiming();
}

void BM_Decode(benchmark::State& st) {
  OpenCvSource src(fileCamera());
  if (!src.open().ok()) {
    st.SkipWithError("cannot open the generated video");
    return;
  }
  cv::Mat bgr;
  for (auto _ : st) {
    nextFrame(st, src, bgr);
    benchmark::DoNotOptimize(bgr.data);
  }
  st.counters["jpeg_bytes"] = g_jpeg_bytes;
  st.SetItemsProcessed(st.iterations());
}

void BM_DecodePreprocess(benchmark::State& st, int w, int h) {
  OpenCvSource src(fileCamera());
  if (!src.open().ok()) {
    st.SkipWithError("cannot open the generated video");
    return;
  }
  Preprocessor pre(outCfg(w, h));
  std::vector<uint8_t> rgb(pre.rgbBytes());
  cv::Mat bgr;
  for (auto _ : st) {
    nextFrame(st, src, bgr);
    pre.toRgb(bgr, rgb);
    benchmark::DoNotOptimize(rgb.data());
  }
  st.SetItemsProcessed(st.iterations());
}

void BM_Preprocess(benchmark::State& st, int w, int h) {
  const cv::Mat bgr = makeFrame(7);
  Preprocessor pre(outCfg(w, h));
  std::vector<uint8_t> rgb(pre.rgbBytes());
  for (auto _ : st) {
    pre.toRgb(bgr, rgb);
    benchmark::DoNotOptimize(rgb.data());
  }
  st.SetItemsProcessed(st.iterations());
}

// Reference only: what OpenCV's own resize + cvtColor cost for the same 224x224 letterbox
// content (224x168). Not used by the capture because cv::resize allocates its tables at every
// call; shown so the cost of our allocation-free resampler is visible.
void BM_OpenCvResizeReference(benchmark::State& st) {
  const cv::Mat bgr = makeFrame(7);
  cv::Mat small;
  cv::Mat rgb;
  for (auto _ : st) {
    cv::resize(bgr, small, cv::Size(224, 168), 0, 0, cv::INTER_AREA);
    cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
    benchmark::DoNotOptimize(rgb.data);
  }
  st.SetItemsProcessed(st.iterations());
}

void BM_NormalizeChw(benchmark::State& st, int w, int h) {
  std::vector<uint8_t> rgb(static_cast<size_t>(w) * h * 3, 100);
  std::vector<float> chw(rgb.size());
  const std::array<float, 3> mean{0.485F, 0.456F, 0.406F};
  const std::array<float, 3> sd{0.229F, 0.224F, 0.225F};
  for (auto _ : st) {
    normalizeChw(rgb, w, h, mean, sd, chw);
    benchmark::DoNotOptimize(chw.data());
  }
  st.SetItemsProcessed(st.iterations());
}

}  // namespace

int main(int argc, char** argv) {
  char tmpl[] = "/tmp/drift-capture-bench-XXXXXX";
  if (mkdtemp(tmpl) == nullptr) {
    std::perror("mkdtemp");
    return 1;
  }
  const std::string dir = tmpl;
  g_video = dir + "/bench640x480.avi";
  if (!writeVideo(g_video)) {
    std::fprintf(stderr, "cannot write %s with cv::VideoWriter (MJPG)\n", g_video.c_str());
    return 1;
  }
  benchmark::RegisterBenchmark("Decode/mjpg640x480", BM_Decode)->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("DecodePreprocess/letterbox224x224", BM_DecodePreprocess, 224, 224)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("DecodePreprocess/640x480", BM_DecodePreprocess, 640, 480)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("Preprocess/letterbox224x224", BM_Preprocess, 224, 224)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("Preprocess/640x480", BM_Preprocess, 640, 480)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("Reference/cv_resize_area_cvtColor224x168", BM_OpenCvResizeReference)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("NormalizeChw/224x224", BM_NormalizeChw, 224, 224)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("NormalizeChw/640x480", BM_NormalizeChw, 640, 480)
      ->Unit(benchmark::kMicrosecond);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}
