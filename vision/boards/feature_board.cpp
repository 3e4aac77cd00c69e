#include "vision/boards/feature_board.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <new>

namespace drift::vision {

namespace {

constexpr const char* kWhat = "feature board";
constexpr uint64_t kMaxBoardBytes = uint64_t{1} << 30;

std::string where(const std::string& name) {
  return std::string(kWhat) + " '" + name + "': ";
}

std::string describe(uint32_t s, uint32_t d) {
  return "max_tokens=" + std::to_string(s) + " dim=" + std::to_string(d);
}

bool allFinite(const float* v, size_t n) noexcept {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// Masks: every byte 0/1 and at least one valid token.
bool masksOk(const uint8_t* is_image, const uint8_t* valid, size_t n) noexcept {
  bool any_valid = false;
  for (size_t i = 0; i < n; ++i) {
    if (is_image[i] > 1 || valid[i] > 1) return false;
    any_valid = any_valid || valid[i] == 1;
  }
  return any_valid;
}

}  // namespace

FeatureMeta featureMetaFrom(std::span<const ObservationMeta> frames) {
  FeatureMeta m;
  m.n_cameras = static_cast<uint32_t>(std::min<size_t>(frames.size(), kFeatureMaxCameras));
  for (uint32_t i = 0; i < m.n_cameras; ++i) {
    m.obs_frame_seq[i] = frames[i].frame_seq;
    if (i == 0 || frames[i].capture_ns < m.obs_capture_ns) {
      m.obs_capture_ns = frames[i].capture_ns;
      m.obs_step = frames[i].step;
      m.obs_state_ns = frames[i].state_ns;
    }
  }
  return m;
}

FeatLayout computeFeatLayout(uint32_t max_tokens, uint32_t dim) {
  FeatLayout l{};
  l.buffers_offset = base::alignUp(sizeof(FeatHeader), 4096);
  l.tokens_offset = sizeof(FeatBufferHeader);
  const uint64_t token_bytes = uint64_t{max_tokens} * dim * sizeof(float);
  l.is_image_offset = l.tokens_offset + base::alignUp(token_bytes, 8);
  l.valid_offset = l.is_image_offset + base::alignUp(max_tokens, 8);
  l.buffer_stride = base::alignUp(l.valid_offset + max_tokens, kBoardCacheLine);
  l.total_bytes = base::alignUp(l.buffers_offset + 2 * l.buffer_stride, 4096);
  uint64_t h = kFnvBasis;
  for (uint64_t v : {uint64_t{kBoardLayoutVersion}, uint64_t{max_tokens}, uint64_t{dim},
                     uint64_t{kFeatureMaxCameras}, uint64_t{sizeof(FeatHeader)},
                     uint64_t{sizeof(FeatBufferHeader)}, l.buffers_offset, l.buffer_stride,
                     l.tokens_offset, l.is_image_offset, l.valid_offset, l.total_bytes}) {
    h = base::fnv1a(h, v);
  }
  l.hash = h;
  return l;
}

Result<void> checkFeatureSpec(const FeatureBoardSpec& s) {
  if (s.max_tokens < 1 || s.max_tokens > kMaxFeatureTokens) {
    return makeError("feature board max_tokens " + std::to_string(s.max_tokens) +
                     " out of range 1.." + std::to_string(kMaxFeatureTokens));
  }
  if (s.dim < 1 || s.dim > kMaxFeatureDim) {
    return makeError("feature board dim " + std::to_string(s.dim) + " out of range 1.." +
                     std::to_string(kMaxFeatureDim));
  }
  if (computeFeatLayout(s.max_tokens, s.dim).total_bytes > kMaxBoardBytes) {
    return makeError("feature board would exceed 1 GiB (" + describe(s.max_tokens, s.dim) + ")");
  }
  return {};
}

Result<FeatureBoard> FeatureBoard::initialise(BoardMapping m, const FeatureBoardSpec& spec) {
  const FeatLayout lay = computeFeatLayout(spec.max_tokens, spec.dim);
  char* b = m.base();
  auto* h = new (b) FeatHeader{};
  initPrefix(h->prefix, kFeatureMagic, sizeof(FeatHeader), lay.hash, lay.total_bytes);
  h->max_tokens = spec.max_tokens;
  h->dim = spec.dim;
  h->max_cameras = kFeatureMaxCameras;
  h->buffers_offset = lay.buffers_offset;
  h->buffer_stride = lay.buffer_stride;
  h->tokens_offset = lay.tokens_offset;
  h->is_image_offset = lay.is_image_offset;
  h->valid_offset = lay.valid_offset;
  new (b + lay.buffers_offset) FeatBufferHeader{};
  new (b + lay.buffers_offset + lay.buffer_stride) FeatBufferHeader{};
  // release: publishes the geometry above to openers (they acquire-load `ready`).
  h->prefix.ready.store(1, std::memory_order_release);
  return FeatureBoard(std::move(m), spec.max_tokens, spec.dim, lay);
}

Result<FeatureBoard> FeatureBoard::create(const std::string& name, const FeatureBoardSpec& spec,
                                          const BoardCreateOptions& opts) {
  if (auto r = checkFeatureSpec(spec); !r) return makeError(where(name) + r.error());
  auto m = BoardMapping::create(name, computeFeatLayout(spec.max_tokens, spec.dim).total_bytes,
                                opts, kWhat);
  if (!m) return makeError(m.error());
  return initialise(std::move(m.value()), spec);
}

Result<FeatureBoard> FeatureBoard::createAnonymous(const FeatureBoardSpec& spec) {
  if (auto r = checkFeatureSpec(spec); !r) return makeError(r.error());
  auto m = BoardMapping::anonymous(computeFeatLayout(spec.max_tokens, spec.dim).total_bytes, kWhat);
  if (!m) return makeError(m.error());
  return initialise(std::move(m.value()), spec);
}

Result<FeatureBoard> FeatureBoard::open(const std::string& name, BoardAccess access,
                                        const FeatureBoardSpec* expected) {
  auto m = BoardMapping::open(name, access == BoardAccess::kWrite, kWhat);
  if (!m) return makeError(m.error());
  const std::string w = where(name);
  if (m->size() < sizeof(FeatHeader)) {
    return makeError(w + "segment is " + std::to_string(m->size()) +
                     " bytes, smaller than the header (truncated)");
  }
  const auto* h = reinterpret_cast<const FeatHeader*>(m->base());  // NOLINT
  if (auto r = validatePrefix(h->prefix, m->size(), kFeatureMagic, sizeof(FeatHeader), w); !r) {
    return makeError(r.error());
  }
  const FeatureBoardSpec spec{h->max_tokens, h->dim};
  if (auto r = checkFeatureSpec(spec); !r) return makeError(w + r.error());
  if (h->max_cameras != kFeatureMaxCameras) {
    return makeError(w + "max_cameras " + std::to_string(h->max_cameras) + ", this build has " +
                     std::to_string(kFeatureMaxCameras));
  }
  const FeatLayout lay = computeFeatLayout(spec.max_tokens, spec.dim);
  if (h->prefix.layout_hash != lay.hash || h->prefix.total_bytes != lay.total_bytes ||
      h->buffers_offset != lay.buffers_offset || h->buffer_stride != lay.buffer_stride ||
      h->tokens_offset != lay.tokens_offset || h->is_image_offset != lay.is_image_offset ||
      h->valid_offset != lay.valid_offset) {
    return makeError(w + "layout hash/sizes/offsets differ from this build's layout (header " +
                     std::to_string(h->prefix.total_bytes) + " bytes, expected " +
                     std::to_string(lay.total_bytes) + " for " +
                     describe(spec.max_tokens, spec.dim) + ")");
  }
  if (m->size() < lay.total_bytes) {
    return makeError(w + "segment is " + std::to_string(m->size()) + " bytes, layout needs " +
                     std::to_string(lay.total_bytes) + " (truncated)");
  }
  if (expected != nullptr &&
      (expected->max_tokens != spec.max_tokens || expected->dim != spec.dim)) {
    return makeError(w + "has " + describe(spec.max_tokens, spec.dim) + ", expected " +
                     describe(expected->max_tokens, expected->dim));
  }
  return FeatureBoard(std::move(m.value()), spec.max_tokens, spec.dim, lay);
}

FeatBufferHeader* FeatureBoard::buffer(uint64_t b) const {
  return reinterpret_cast<FeatBufferHeader*>(  // NOLINT
      map_.base() + lay_.buffers_offset + b * lay_.buffer_stride);
}

std::atomic<uint64_t>* FeatureBoard::words(FeatBufferHeader* buf, uint64_t offset) const {
  return reinterpret_cast<std::atomic<uint64_t>*>(reinterpret_cast<char*>(buf) +  // NOLINT
                                                  offset);
}

uint64_t FeatureBoard::latestSeq() const noexcept {
  // acquire: pairs with the writer's release of `latest`.
  return header()->latest.load(std::memory_order_acquire) >> 1;
}

BoardStatus FeatureBoard::write(const FeatureMeta& meta, std::span<const float> tokens,
                                std::span<const uint8_t> is_image,
                                std::span<const uint8_t> valid) noexcept {
  if (!map_.writable()) return BoardStatus::kBadArgument;
  const uint32_t s = meta.tokens;
  if (s < 1 || s > max_tokens_ || meta.dim != dim_ || meta.n_cameras > kFeatureMaxCameras ||
      tokens.size() != size_t{s} * dim_ || is_image.size() != s || valid.size() != s ||
      !masksOk(is_image.data(), valid.data(), s)) {
    return BoardStatus::kBadArgument;
  }
  if (!allFinite(tokens.data(), tokens.size())) return BoardStatus::kNonFinite;
  FeatHeader* h = header();
  // acquire: another (earlier) writer process may have stored it; pairs with its release.
  const uint64_t latest = h->latest.load(std::memory_order_acquire);
  const uint64_t seq = meta.feature_seq == 0 ? (latest >> 1) + 1 : meta.feature_seq;
  if (seq <= (latest >> 1)) return BoardStatus::kBadArgument;
  const uint64_t b = latest == 0 ? 0 : ((latest & 1U) ^ 1U);
  FeatBufferHeader* buf = buffer(b);
  // relaxed: the generation is stored only by the (single) writer.
  const uint64_t odd = nextOdd(buf->gen.load(std::memory_order_relaxed));
  // relaxed: ordered before the payload by the release stores that follow (board_common).
  buf->gen.store(odd, std::memory_order_relaxed);
  // release (each field): a reader acquiring any of them also sees the odd generation.
  buf->feature_seq.store(seq, std::memory_order_release);
  buf->n_cameras.store(meta.n_cameras, std::memory_order_release);
  buf->tokens.store(s, std::memory_order_release);
  for (uint32_t i = 0; i < kFeatureMaxCameras; ++i) {
    // release: as above; unused entries are zeroed.
    buf->obs_frame_seq[i].store(i < meta.n_cameras ? meta.obs_frame_seq[i] : 0,
                                std::memory_order_release);
  }
  buf->obs_capture_ns.store(meta.obs_capture_ns, std::memory_order_release);
  buf->obs_step.store(meta.obs_step, std::memory_order_release);
  buf->obs_state_ns.store(meta.obs_state_ns, std::memory_order_release);
  buf->written_ns.store(meta.written_ns != 0 ? meta.written_ns : monotonicNs(),
                        std::memory_order_release);
  buf->dim.store(dim_, std::memory_order_release);
  buf->writer_pid.store(meta.writer_pid != 0 ? meta.writer_pid : static_cast<uint32_t>(::getpid()),
                        std::memory_order_release);
  storeWords(words(buf, lay_.tokens_offset), tokens.data(), tokens.size_bytes());
  storeWords(words(buf, lay_.is_image_offset), is_image.data(), s);
  storeWords(words(buf, lay_.valid_offset), valid.data(), s);
  // release: the fields and payload above happen-before a reader acquiring this value.
  buf->gen.store(odd + 1, std::memory_order_release);
  // release: publishes the complete buffer to readers that acquire `latest`.
  h->latest.store(seq << 1 | b, std::memory_order_release);
  return BoardStatus::kOk;
}

BoardStatus FeatureBoard::read(FeatureMeta& meta, std::span<float> tokens,
                               std::span<uint8_t> is_image,
                               std::span<uint8_t> valid) const noexcept {
  if (tokens.size() < size_t{max_tokens_} * dim_ || is_image.size() < max_tokens_ ||
      valid.size() < max_tokens_) {
    return BoardStatus::kBadArgument;
  }
  const FeatHeader* h = header();
  for (uint32_t attempt = 0; attempt < kReadAttempts; ++attempt) {
    // acquire: pairs with the writer's release of `latest`; that buffer is complete.
    const uint64_t latest = h->latest.load(std::memory_order_acquire);
    if (latest == 0) return BoardStatus::kEmpty;
    FeatBufferHeader* buf = buffer(latest & 1U);
    // acquire: pairs with the writer's final release of the generation.
    const uint64_t g1 = buf->gen.load(std::memory_order_acquire);
    if ((g1 & 1U) != 0) continue;  // lapped twice: the writer is refilling this buffer
    // acquire (each field): pairs with the writer's release stores (board_common.hpp).
    meta.feature_seq = buf->feature_seq.load(std::memory_order_acquire);
    meta.n_cameras = buf->n_cameras.load(std::memory_order_acquire);
    meta.tokens = buf->tokens.load(std::memory_order_acquire);
    for (uint32_t i = 0; i < kFeatureMaxCameras; ++i) {
      meta.obs_frame_seq[i] = buf->obs_frame_seq[i].load(std::memory_order_acquire);
    }
    meta.obs_capture_ns = buf->obs_capture_ns.load(std::memory_order_acquire);
    meta.obs_step = buf->obs_step.load(std::memory_order_acquire);
    meta.obs_state_ns = buf->obs_state_ns.load(std::memory_order_acquire);
    meta.written_ns = buf->written_ns.load(std::memory_order_acquire);
    meta.dim = buf->dim.load(std::memory_order_acquire);
    meta.writer_pid = buf->writer_pid.load(std::memory_order_acquire);
    // Copy no more than the geometry validated at open, whatever `tokens` says.
    const uint32_t s = std::min(meta.tokens, max_tokens_);
    loadWords(tokens.data(), words(buf, lay_.tokens_offset), size_t{s} * dim_ * sizeof(float));
    loadWords(is_image.data(), words(buf, lay_.is_image_offset), s);
    loadWords(valid.data(), words(buf, lay_.valid_offset), s);
    // relaxed: ordered after the payload loads by their acquire semantics.
    if (buf->gen.load(std::memory_order_relaxed) != g1) continue;
    if (meta.tokens < 1 || meta.tokens > max_tokens_ || meta.dim != dim_ ||
        meta.n_cameras > kFeatureMaxCameras || meta.feature_seq == 0 ||
        meta.feature_seq < (latest >> 1) || !masksOk(is_image.data(), valid.data(), s)) {
      return BoardStatus::kCorrupt;
    }
    if (!allFinite(tokens.data(), size_t{s} * dim_)) return BoardStatus::kNonFinite;
    return BoardStatus::kOk;
  }
  return BoardStatus::kBusy;
}

}  // namespace drift::vision
