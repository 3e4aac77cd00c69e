#include "vision/pipeline/builtin_source.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>

#include "base/clock.hpp"

namespace drift::vision {

Result<std::unique_ptr<BuiltinFeatureSource>> BuiltinFeatureSource::create(
    const config::FeatureSourceConfig& f, const ObservationBoard& obs, FeatureBoard& feat,
    std::vector<int64_t> staleness_ns) {
  const auto n_cam = static_cast<int>(obs.cameras());
  auto enc = VisionEncoder::load(f.encoder_weights, n_cam, f.encoder_threads);
  if (!enc) return makeError("policy.features.builtin.weights: " + enc.error());
  const EncoderDims& d = enc->dims();
  const std::string where = "policy.features.builtin.weights (" + f.encoder_weights + "): ";
  if (static_cast<int>(obs.width()) != d.image_size ||
      static_cast<int>(obs.height()) != d.image_size) {
    return makeError(where + "the encoder takes " + std::to_string(d.image_size) + "x" +
                     std::to_string(d.image_size) + " frames but the cameras' preprocess size is " +
                     std::to_string(obs.width()) + "x" + std::to_string(obs.height()) +
                     " (cameras[].preprocess.width/height)");
  }
  if (static_cast<int>(feat.dim()) != d.vl_dim) {
    return makeError(where + "the encoder's vl_dim (" + std::to_string(d.vl_dim) +
                     ") differs from the head's (" + std::to_string(feat.dim()) + ")");
  }
  if (enc->outputTokens(n_cam) > static_cast<int>(feat.maxTokens())) {
    return makeError(where + std::to_string(enc->outputTokens(n_cam)) + " tokens for " +
                     std::to_string(n_cam) + " camera(s) exceed policy.features.max_tokens (" +
                     std::to_string(feat.maxTokens()) + ")");
  }
  return std::unique_ptr<BuiltinFeatureSource>(
      new BuiltinFeatureSource(std::move(enc.value()), f, obs, feat, std::move(staleness_ns)));
}

BuiltinFeatureSource::BuiltinFeatureSource(VisionEncoder enc, const config::FeatureSourceConfig& f,
                                           const ObservationBoard& obs, FeatureBoard& feat,
                                           std::vector<int64_t> staleness_ns)
    : enc_(std::move(enc)),
      obs_(obs),
      feat_(feat),
      staleness_ns_(std::move(staleness_ns)),
      period_ns_(static_cast<int64_t>(1e9 / f.encoder_rate_hz)),
      n_cam_(obs.cameras()) {
  text_ids_ = enc_.tokenize(f.instruction);
  const int s = enc_.outputTokens(static_cast<int>(n_cam_));
  const size_t img = static_cast<size_t>(enc_.dims().image_size) * enc_.dims().image_size;
  metas_.resize(n_cam_);
  last_seq_.assign(n_cam_, 0);
  for (uint32_t c = 0; c < n_cam_; ++c) {
    rgb_.emplace_back(obs.pixelBytes());
    chw_.emplace_back(3 * img);
  }
  for (uint32_t c = 0; c < n_cam_; ++c)
    views_.emplace_back(chw_[c]);
  tokens_.resize(static_cast<size_t>(s) * enc_.dims().vl_dim);
  is_image_.resize(static_cast<size_t>(s));
  valid_.resize(static_cast<size_t>(s));
}

BuiltinFeatureSource::~BuiltinFeatureSource() {
  stop();
}

Result<void> BuiltinFeatureSource::start() {
  if (thread_.joinable()) return makeError("builtin feature source already started");
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this] { run(); });
  return {};
}

void BuiltinFeatureSource::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool BuiltinFeatureSource::step(int64_t now_ns) {
  bool changed = false;
  for (uint32_t c = 0; c < n_cam_; ++c) {
    ObservationMeta m;
    const BoardStatus st = obs_.readLatest(c, m, {});  // meta only: cheap
    if (st == BoardStatus::kEmpty) return false;
    if (st != BoardStatus::kOk) {
      skipped_busy_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    if (now_ns - m.capture_ns > staleness_ns_[c]) {
      skipped_stale_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    changed = changed || m.frame_seq != last_seq_[c];
  }
  if (!changed) return false;
  for (uint32_t c = 0; c < n_cam_; ++c) {
    const BoardStatus st = obs_.readLatest(c, metas_[c], rgb_[c]);
    if (st != BoardStatus::kOk) {
      skipped_busy_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    if (enc_.preprocessRgb8(rgb_[c], chw_[c]) != EncoderStatus::kOk) {
      errors_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
  }
  const int64_t t0 = base::monotonicNs();
  const EncoderStatus es = enc_.encode(views_, text_ids_, tokens_, is_image_, valid_);
  const int64_t dt = base::monotonicNs() - t0;
  if (es != EncoderStatus::kOk) {
    errors_.fetch_add(1, std::memory_order_relaxed);
    std::fprintf(stderr, "drift-vision: builtin encoder: %s\n", encoderStatusMessage(es));
    return false;
  }
  FeatureMeta fm = featureMetaFrom(metas_);
  fm.tokens = static_cast<uint32_t>(is_image_.size());
  fm.dim = static_cast<uint32_t>(enc_.dims().vl_dim);
  const BoardStatus ws = feat_.write(fm, tokens_, is_image_, valid_);
  if (ws != BoardStatus::kOk) {
    errors_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  for (uint32_t c = 0; c < n_cam_; ++c)
    last_seq_[c] = metas_[c].frame_seq;
  encodings_.fetch_add(1, std::memory_order_relaxed);
  last_encode_ns_.store(dt, std::memory_order_relaxed);
  if (dt > max_encode_ns_.load(std::memory_order_relaxed))
    max_encode_ns_.store(dt, std::memory_order_relaxed);
  return true;
}

void BuiltinFeatureSource::run() {
  pthread_setname_np(pthread_self(), "drift-encoder");
  int64_t next = base::monotonicNs();
  std::unique_lock<std::mutex> l(mu_);
  while (!stop_) {
    l.unlock();
    const int64_t now = base::monotonicNs();
    const bool wrote = step(now);
    l.lock();
    // After an encoding wait a full period; otherwise poll for the next frame at 2 ms.
    next = wrote ? std::max(next + period_ns_, now) : now + 2'000'000;
    cv_.wait_for(l, std::chrono::nanoseconds(next - base::monotonicNs()), [this] { return stop_; });
  }
}

BuiltinFeatureSource::Stats BuiltinFeatureSource::stats() const {
  constexpr auto r = std::memory_order_relaxed;
  return {encodings_.load(r), skipped_stale_.load(r),  skipped_busy_.load(r),
          errors_.load(r),    last_encode_ns_.load(r), max_encode_ns_.load(r)};
}

std::string BuiltinFeatureSource::statsJson() const {
  const Stats s = stats();
  return "{\"encodings\":" + std::to_string(s.encodings) +
         ",\"skipped_stale\":" + std::to_string(s.skipped_stale) +
         ",\"skipped_busy\":" + std::to_string(s.skipped_busy) +
         ",\"errors\":" + std::to_string(s.errors) +
         ",\"last_encode_us\":" + std::to_string(s.last_encode_ns / 1000) +
         ",\"max_encode_us\":" + std::to_string(s.max_encode_ns / 1000) + "}";
}

}  // namespace drift::vision
