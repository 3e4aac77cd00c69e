#include "vision/boards/observation_board.hpp"

#include <algorithm>
#include <new>

namespace drift::vision {

namespace {

constexpr const char* kWhat = "observation board";
constexpr uint64_t kMaxBoardBytes = uint64_t{1} << 30;

std::string where(const std::string& name) {
  return std::string(kWhat) + " '" + name + "': ";
}

std::string describe(const ObservationBoardSpec& s) {
  std::string c;
  for (const auto& n : s.cameras)
    c += (c.empty() ? "" : ",") + n;
  return "cameras=[" + c + "] " + std::to_string(s.width) + "x" + std::to_string(s.height) +
         " joints=" + std::to_string(s.joints);
}

}  // namespace

ObsLayout computeObsLayout(uint32_t cameras, uint32_t width, uint32_t height, uint32_t joints) {
  ObsLayout l{};
  l.pixel_bytes = uint64_t{width} * height * kObsChannels;
  l.instruction_offset = sizeof(ObsHeader);
  l.cameras_offset = base::alignUp(l.instruction_offset + sizeof(ObsInstructionBlock), 4096);
  l.buffer_offset = sizeof(ObsCameraControl);
  l.pixels_offset = sizeof(ObsBufferHeader);
  l.buffer_stride = base::alignUp(l.pixels_offset + l.pixel_bytes, kBoardCacheLine);
  l.camera_stride = base::alignUp(l.buffer_offset + 2 * l.buffer_stride, 4096);
  l.total_bytes = l.cameras_offset + uint64_t{cameras} * l.camera_stride;
  uint64_t h = kFnvBasis;
  for (uint64_t v :
       {uint64_t{kBoardLayoutVersion}, uint64_t{cameras}, uint64_t{width}, uint64_t{height},
        uint64_t{kObsChannels}, uint64_t{joints}, uint64_t{kInstructionCapacity},
        uint64_t{kObsMaxJoints}, uint64_t{sizeof(ObsHeader)}, uint64_t{sizeof(ObsBufferHeader)},
        uint64_t{sizeof(ObsInstructionBlock)}, l.pixel_bytes, l.instruction_offset,
        l.cameras_offset, l.camera_stride, l.buffer_offset, l.buffer_stride, l.pixels_offset,
        l.total_bytes}) {
    h = base::fnv1a(h, v);
  }
  l.hash = h;
  return l;
}

Result<void> checkObservationSpec(const ObservationBoardSpec& s) {
  if (s.cameras.empty() || s.cameras.size() > kMaxCameras) {
    return makeError("observation board needs 1.." + std::to_string(kMaxCameras) +
                     " cameras, got " + std::to_string(s.cameras.size()));
  }
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    const auto& n = s.cameras[i];
    if (n.empty() || n.size() >= kCameraNameBytes || n.find('\0') != std::string::npos) {
      return makeError("camera name '" + n + "' must have 1..31 characters");
    }
    if (std::find(s.cameras.begin(), s.cameras.begin() + static_cast<long>(i), n) !=
        s.cameras.begin() + static_cast<long>(i)) {
      return makeError("camera name '" + n + "' appears twice");
    }
  }
  if (s.width < 1 || s.width > kMaxImageSide || s.height < 1 || s.height > kMaxImageSide) {
    return makeError("observation board image size " + std::to_string(s.width) + "x" +
                     std::to_string(s.height) + " out of range 1.." +
                     std::to_string(kMaxImageSide));
  }
  if (s.joints > kObsMaxJoints) {
    return makeError("observation board joints " + std::to_string(s.joints) + " > " +
                     std::to_string(kObsMaxJoints));
  }
  const auto lay =
      computeObsLayout(static_cast<uint32_t>(s.cameras.size()), s.width, s.height, s.joints);
  if (lay.total_bytes > kMaxBoardBytes) return makeError("observation board would exceed 1 GiB");
  return {};
}

ObservationBoard::ObservationBoard(BoardMapping m, std::vector<std::string> names, uint32_t w,
                                   uint32_t h, uint32_t j, const ObsLayout& lay)
    : map_(std::move(m)), names_(std::move(names)), width_(w), height_(h), joints_(j), lay_(lay) {
  if (map_.writable()) {
    staging_.resize(names_.size());
    for (auto& s : staging_)
      s.assign(lay_.pixel_bytes, 0);
  }
}

Result<ObservationBoard> ObservationBoard::initialise(BoardMapping m,
                                                      const ObservationBoardSpec& spec) {
  const auto n = static_cast<uint32_t>(spec.cameras.size());
  const ObsLayout lay = computeObsLayout(n, spec.width, spec.height, spec.joints);
  char* b = m.base();
  auto* h = new (b) ObsHeader{};
  initPrefix(h->prefix, kObservationMagic, sizeof(ObsHeader), lay.hash, lay.total_bytes);
  h->cameras = n;
  h->width = spec.width;
  h->height = spec.height;
  h->channels = kObsChannels;
  h->joints = spec.joints;
  h->instruction_capacity = kInstructionCapacity;
  h->max_joints = kObsMaxJoints;
  h->pixel_bytes = lay.pixel_bytes;
  h->instruction_offset = lay.instruction_offset;
  h->cameras_offset = lay.cameras_offset;
  h->camera_stride = lay.camera_stride;
  h->buffer_offset = lay.buffer_offset;
  h->buffer_stride = lay.buffer_stride;
  h->pixels_offset = lay.pixels_offset;
  for (uint32_t i = 0; i < n; ++i) {
    std::memcpy(h->camera_names[i], spec.cameras[i].data(), spec.cameras[i].size());
  }
  new (b + lay.instruction_offset) ObsInstructionBlock{};
  for (uint32_t c = 0; c < n; ++c) {
    char* cb = b + lay.cameras_offset + c * lay.camera_stride;
    new (cb) ObsCameraControl{};
    new (cb + lay.buffer_offset) ObsBufferHeader{};
    new (cb + lay.buffer_offset + lay.buffer_stride) ObsBufferHeader{};
  }
  // release: publishes the geometry above to openers (they acquire-load `ready`).
  h->prefix.ready.store(1, std::memory_order_release);
  return ObservationBoard(std::move(m), spec.cameras, spec.width, spec.height, spec.joints, lay);
}

Result<ObservationBoard> ObservationBoard::create(const std::string& name,
                                                  const ObservationBoardSpec& spec,
                                                  const BoardCreateOptions& opts) {
  if (auto r = checkObservationSpec(spec); !r) return makeError(where(name) + r.error());
  const auto lay = computeObsLayout(static_cast<uint32_t>(spec.cameras.size()), spec.width,
                                    spec.height, spec.joints);
  auto m = BoardMapping::create(name, lay.total_bytes, opts, kWhat);
  if (!m) return makeError(m.error());
  return initialise(std::move(m.value()), spec);
}

Result<ObservationBoard> ObservationBoard::createAnonymous(const ObservationBoardSpec& spec) {
  if (auto r = checkObservationSpec(spec); !r) return makeError(r.error());
  const auto lay = computeObsLayout(static_cast<uint32_t>(spec.cameras.size()), spec.width,
                                    spec.height, spec.joints);
  auto m = BoardMapping::anonymous(lay.total_bytes, kWhat);
  if (!m) return makeError(m.error());
  return initialise(std::move(m.value()), spec);
}

Result<ObservationBoard> ObservationBoard::open(const std::string& name, BoardAccess access,
                                                const ObservationBoardSpec* expected) {
  auto m = BoardMapping::open(name, access == BoardAccess::kWrite, kWhat);
  if (!m) return makeError(m.error());
  const std::string w = where(name);
  if (m->size() < sizeof(ObsHeader)) {
    return makeError(w + "segment is " + std::to_string(m->size()) +
                     " bytes, smaller than the header (truncated)");
  }
  const auto* h = reinterpret_cast<const ObsHeader*>(m->base());  // NOLINT
  if (auto r = validatePrefix(h->prefix, m->size(), kObservationMagic, sizeof(ObsHeader), w); !r) {
    return makeError(r.error());
  }
  ObservationBoardSpec spec;
  spec.width = h->width;
  spec.height = h->height;
  spec.joints = h->joints;
  if (h->cameras < 1 || h->cameras > kMaxCameras) {
    return makeError(w + "camera count " + std::to_string(h->cameras) + " out of range");
  }
  for (uint32_t i = 0; i < h->cameras; ++i) {
    const char* n = h->camera_names[i];
    const size_t len = strnlen(n, kCameraNameBytes);
    if (len == kCameraNameBytes) {
      return makeError(w + "camera name " + std::to_string(i) + " is not NUL-terminated");
    }
    spec.cameras.emplace_back(n, len);
  }
  if (auto r = checkObservationSpec(spec); !r) return makeError(w + r.error());
  if (h->channels != kObsChannels || h->instruction_capacity != kInstructionCapacity ||
      h->max_joints != kObsMaxJoints) {
    return makeError(w + "channels/instruction capacity/max joints differ from this build's");
  }
  const ObsLayout lay = computeObsLayout(h->cameras, spec.width, spec.height, spec.joints);
  if (h->prefix.layout_hash != lay.hash || h->prefix.total_bytes != lay.total_bytes ||
      h->pixel_bytes != lay.pixel_bytes || h->instruction_offset != lay.instruction_offset ||
      h->cameras_offset != lay.cameras_offset || h->camera_stride != lay.camera_stride ||
      h->buffer_offset != lay.buffer_offset || h->buffer_stride != lay.buffer_stride ||
      h->pixels_offset != lay.pixels_offset) {
    return makeError(w + "layout hash/sizes/offsets differ from this build's layout (header " +
                     std::to_string(h->prefix.total_bytes) + " bytes, expected " +
                     std::to_string(lay.total_bytes) + " for " + describe(spec) + ")");
  }
  if (m->size() < lay.total_bytes) {
    return makeError(w + "segment is " + std::to_string(m->size()) + " bytes, layout needs " +
                     std::to_string(lay.total_bytes) + " (truncated)");
  }
  if (expected != nullptr && (expected->cameras != spec.cameras || expected->width != spec.width ||
                              expected->height != spec.height || expected->joints != spec.joints)) {
    return makeError(w + "has " + describe(spec) + ", expected " + describe(*expected));
  }
  return ObservationBoard(std::move(m.value()), std::move(spec.cameras), spec.width, spec.height,
                          spec.joints, lay);
}

ObsInstructionBlock* ObservationBoard::instruction() const {
  return reinterpret_cast<ObsInstructionBlock*>(map_.base() + lay_.instruction_offset);  // NOLINT
}

ObsCameraControl* ObservationBoard::control(uint32_t cam) const {
  return reinterpret_cast<ObsCameraControl*>(  // NOLINT
      map_.base() + lay_.cameras_offset + cam * lay_.camera_stride);
}

ObsBufferHeader* ObservationBoard::buffer(uint32_t cam, uint64_t b) const {
  return reinterpret_cast<ObsBufferHeader*>(  // NOLINT
      map_.base() + lay_.cameras_offset + cam * lay_.camera_stride + lay_.buffer_offset +
      b * lay_.buffer_stride);
}

std::atomic<uint64_t>* ObservationBoard::pixelWords(ObsBufferHeader* buf) const {
  return reinterpret_cast<std::atomic<uint64_t>*>(         // NOLINT
      reinterpret_cast<char*>(buf) + lay_.pixels_offset);  // NOLINT
}

int ObservationBoard::cameraIndex(std::string_view n) const {
  for (size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] == n) return static_cast<int>(i);
  }
  return -1;
}

std::span<uint8_t> ObservationBoard::beginWrite(uint32_t cam) noexcept {
  if (cam >= staging_.size()) return {};
  return {staging_[cam].data(), staging_[cam].size()};
}

uint64_t ObservationBoard::commitWrite(uint32_t cam, const ObservationMeta& meta) noexcept {
  if (cam >= staging_.size() || meta.joints > joints_) return 0;
  ObsCameraControl* ctl = control(cam);
  // relaxed: `latest` of this camera is stored only by this thread.
  const uint64_t latest = ctl->latest.load(std::memory_order_relaxed);
  const uint64_t b = latest == 0 ? 0 : ((latest & 1U) ^ 1U);
  const uint64_t seq = (latest >> 1) + 1;
  ObsBufferHeader* buf = buffer(cam, b);
  // relaxed: the back buffer's generation is stored only by this thread.
  const uint64_t odd = nextOdd(buf->gen.load(std::memory_order_relaxed));
  // relaxed: ordered before the payload by the release stores that follow (see board_common).
  buf->gen.store(odd, std::memory_order_relaxed);
  // release (each field): a reader acquiring any of them also sees the odd generation.
  buf->frame_seq.store(seq, std::memory_order_release);
  buf->capture_ns.store(meta.capture_ns, std::memory_order_release);
  buf->step.store(meta.step, std::memory_order_release);
  buf->state_ns.store(meta.state_ns, std::memory_order_release);
  buf->joints.store(meta.joints, std::memory_order_release);
  buf->width.store(width_, std::memory_order_release);
  buf->height.store(height_, std::memory_order_release);
  buf->channels.store(kObsChannels, std::memory_order_release);
  for (uint32_t i = 0; i < kObsMaxJoints; ++i) {
    // release: as above; unused entries are zeroed so the buffer is deterministic.
    buf->q[i].store(i < meta.joints ? meta.q[i] : 0.0, std::memory_order_release);
  }
  storeWords(pixelWords(buf), staging_[cam].data(), lay_.pixel_bytes);
  // release: the fields and pixels above happen-before a reader that acquires this value.
  buf->gen.store(odd + 1, std::memory_order_release);
  // release: publishes the complete buffer to readers that acquire `latest`.
  ctl->latest.store(seq << 1 | b, std::memory_order_release);
  return seq;
}

BoardStatus ObservationBoard::readLatest(uint32_t cam, ObservationMeta& meta,
                                         std::span<uint8_t> pixels) const noexcept {
  if (cam >= names_.size()) return BoardStatus::kBadArgument;
  if (!pixels.empty() && pixels.size() < lay_.pixel_bytes) return BoardStatus::kBadArgument;
  const ObsCameraControl* ctl = control(cam);
  for (uint32_t attempt = 0; attempt < kReadAttempts; ++attempt) {
    // acquire: pairs with the writer's release of `latest`; that buffer is complete.
    const uint64_t latest = ctl->latest.load(std::memory_order_acquire);
    if (latest == 0) return BoardStatus::kEmpty;
    ObsBufferHeader* buf = buffer(cam, latest & 1U);
    // acquire: pairs with the writer's final release of the generation.
    const uint64_t g1 = buf->gen.load(std::memory_order_acquire);
    if ((g1 & 1U) != 0) continue;  // lapped twice: the writer is refilling this buffer
    // acquire (each field): pairs with the writer's release stores (board_common.hpp).
    meta.frame_seq = buf->frame_seq.load(std::memory_order_acquire);
    meta.capture_ns = buf->capture_ns.load(std::memory_order_acquire);
    meta.step = buf->step.load(std::memory_order_acquire);
    meta.state_ns = buf->state_ns.load(std::memory_order_acquire);
    meta.joints = buf->joints.load(std::memory_order_acquire);
    meta.width = buf->width.load(std::memory_order_acquire);
    meta.height = buf->height.load(std::memory_order_acquire);
    const uint32_t channels = buf->channels.load(std::memory_order_acquire);
    for (uint32_t i = 0; i < kObsMaxJoints; ++i) {
      meta.q[i] = buf->q[i].load(std::memory_order_acquire);  // acquire: as above
    }
    if (!pixels.empty()) loadWords(pixels.data(), pixelWords(buf), lay_.pixel_bytes);
    // relaxed: ordered after the payload loads by their acquire semantics.
    if (buf->gen.load(std::memory_order_relaxed) != g1) continue;
    if (meta.joints > joints_ || meta.width != width_ || meta.height != height_ ||
        channels != kObsChannels || meta.frame_seq == 0 || meta.frame_seq < (latest >> 1)) {
      return BoardStatus::kCorrupt;
    }
    return BoardStatus::kOk;
  }
  return BoardStatus::kBusy;
}

uint64_t ObservationBoard::latestFrameSeq(uint32_t cam) const noexcept {
  if (cam >= names_.size()) return 0;
  // acquire: pairs with the writer's release of `latest`.
  return control(cam)->latest.load(std::memory_order_acquire) >> 1;
}

BoardStatus ObservationBoard::writeInstruction(std::string_view text) noexcept {
  if (!map_.writable() || text.size() > kInstructionCapacity) return BoardStatus::kBadArgument;
  ObsInstructionBlock* ib = instruction();
  // relaxed: the instruction block is stored only by the (single) instruction writer.
  const uint64_t odd = nextOdd(ib->gen.load(std::memory_order_relaxed));
  const uint64_t seq = ib->instruction_seq.load(std::memory_order_relaxed) + 1;
  // relaxed: ordered before the payload by the release stores that follow.
  ib->gen.store(odd, std::memory_order_relaxed);
  // release: a reader acquiring the length also sees the odd generation.
  ib->length.store(static_cast<uint32_t>(text.size()), std::memory_order_release);
  storeWords(ib->text, text.data(), text.size());
  // release: as the length.
  ib->instruction_seq.store(seq, std::memory_order_release);
  // release: the text above happens-before a reader that acquires this even value.
  ib->gen.store(odd + 1, std::memory_order_release);
  return BoardStatus::kOk;
}

BoardStatus ObservationBoard::readInstruction(std::string& out, uint64_t* instruction_seq) const {
  const ObsInstructionBlock* ib = instruction();
  char text[kInstructionCapacity];
  for (uint32_t attempt = 0; attempt < kReadAttempts; ++attempt) {
    // acquire: pairs with the writer's final release of the generation.
    const uint64_t g1 = ib->gen.load(std::memory_order_acquire);
    if ((g1 & 1U) != 0) continue;
    if (g1 == 0) return BoardStatus::kEmpty;
    // acquire: pairs with the writer's release stores of the fields.
    const uint32_t len = ib->length.load(std::memory_order_acquire);
    const uint64_t seq = ib->instruction_seq.load(std::memory_order_acquire);
    const uint32_t n = std::min(len, kInstructionCapacity);
    loadWords(text, ib->text, n);
    // relaxed: ordered after the payload loads by their acquire semantics.
    if (ib->gen.load(std::memory_order_relaxed) != g1) continue;
    if (len > kInstructionCapacity) return BoardStatus::kCorrupt;
    out.assign(text, n);
    if (instruction_seq != nullptr) *instruction_seq = seq;
    return BoardStatus::kOk;
  }
  return BoardStatus::kBusy;
}

uint64_t ObservationBoard::instructionSeq() const noexcept {
  // acquire: pairs with the writer's release of instruction_seq.
  return instruction()->instruction_seq.load(std::memory_order_acquire);
}

void ObservationBoard::beat(int64_t now_ns) noexcept {
  if (!map_.writable()) return;
  // relaxed: a liveness stamp, orders nothing.
  header()->heartbeat_ns.store(now_ns, std::memory_order_relaxed);
}

int64_t ObservationBoard::heartbeatNs() const noexcept {
  // relaxed: a liveness stamp, orders nothing.
  return header()->heartbeat_ns.load(std::memory_order_relaxed);
}

}  // namespace drift::vision
