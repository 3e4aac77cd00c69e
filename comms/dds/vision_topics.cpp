#include "comms/dds/vision_topics.hpp"

#include <cmath>
#include <cstring>
#include <ctime>

#include "base/clock.hpp"
#include "drift_vision.h"

namespace drift::comms::dds {

static_assert(kVisionMaxJoints == drift_msg_kVisionMaxJoints);
static_assert(kVisionMaxImageBytes == drift_msg_kVisionMaxImageBytes);
static_assert(kVisionMaxObsFrames == drift_msg_kVisionMaxObsFrames);
static_assert(kVisionMaxTokens == drift_msg_kVisionMaxTokens);
static_assert(kVisionMaxFeatureFloats == drift_msg_kVisionMaxFeatureFloats);
static_assert(sizeof(drift_msg_ObservationFrame::robot) == kVisionMaxNameChars + 1);
static_assert(sizeof(drift_msg_ObservationFrame::instruction) == kVisionMaxInstructionChars + 1);

namespace {

// Copies `s` into a bounded IDL string (char[N+1]); false when it does not fit.
template <size_t N>
bool copyBounded(char (&dst)[N], std::string_view s) {
  if (s.size() >= N) return false;
  std::memcpy(dst, s.data(), s.size());
  dst[s.size()] = '\0';
  return true;
}

template <typename Seq, typename T>
void viewSeq(Seq& seq, std::span<const T> v) {
  seq._buffer = const_cast<T*>(v.data());  // NOLINT: read-only use by dds_write
  seq._length = seq._maximum = static_cast<uint32_t>(v.size());
  seq._release = false;
}

}  // namespace

VisionTopicNames visionTopicNames(std::string_view prefix) {
  std::string p(prefix);
  while (!p.empty() && p.back() == '/')
    p.pop_back();
  return {p + "/observation", p + "/features"};
}

QosSpec defaultObservationQos() {
  return QosSpec{Reliability::kBestEffort, 1, Durability::kVolatile};
}

QosSpec defaultFeatureQos() {
  return QosSpec{Reliability::kReliable, 1, Durability::kVolatile};
}

// ---- observations -------------------------------------------------------------------------

VisionObservationPublisher::VisionObservationPublisher()
    : sample_(std::make_unique<drift_msg_ObservationFrame>()) {}

VisionObservationPublisher::~VisionObservationPublisher() {
  writer_.reset();
  topic_.reset();
}

Result<std::unique_ptr<VisionObservationPublisher>> VisionObservationPublisher::create(
    Participant& participant, const VisionObservationPublisherConfig& cfg) {
  std::unique_ptr<VisionObservationPublisher> p(new VisionObservationPublisher());
  p->cfg_ = cfg;
  auto t = participant.topic(&drift_msg_ObservationFrame_desc, cfg.topic);
  if (!t) return makeError("vision observations: " + t.error());
  p->topic_ = std::move(t.value());
  auto w = participant.writer(p->topic_, cfg.qos);
  if (!w) return makeError("vision observations: topic '" + cfg.topic + "': " + w.error());
  p->writer_ = std::move(w.value());
  return p;
}

Result<void> VisionObservationPublisher::publish(const ObservationIn& o) {
  const uint64_t bytes = uint64_t{o.width} * o.height * 3;
  if (o.rgb.size() != bytes) {
    return makeError("vision observation: camera " + std::to_string(o.camera) + ": rgb has " +
                     std::to_string(o.rgb.size()) + " bytes, " + std::to_string(o.width) + "x" +
                     std::to_string(o.height) + "x3 needs " + std::to_string(bytes));
  }
  if (bytes > kVisionMaxImageBytes) {
    return makeError("vision observation: image of " + std::to_string(bytes) +
                     " bytes is over the wire bound of " + std::to_string(kVisionMaxImageBytes));
  }
  if (o.q.size() > kVisionMaxJoints) {
    return makeError("vision observation: more than " + std::to_string(kVisionMaxJoints) +
                     " joints");
  }
  drift_msg_ObservationFrame& s = *sample_;
  if (!copyBounded(s.robot, o.robot) || !copyBounded(s.camera_name, o.camera_name) ||
      !copyBounded(s.instruction, o.instruction)) {
    return makeError("vision observation: robot/camera name over " +
                     std::to_string(kVisionMaxNameChars) + " or instruction over " +
                     std::to_string(kVisionMaxInstructionChars) + " characters");
  }
  s.camera = o.camera;
  s.frame_seq = o.frame_seq;
  s.capture_ns = o.capture_ns;
  s.step = o.step;
  s.state_ns = o.state_ns;
  viewSeq(s.q, o.q);
  s.width = o.width;
  s.height = o.height;
  viewSeq(s.rgb, o.rgb);
  s.instruction_seq = o.instruction_seq;
  const dds_return_t rc = dds_write(writer_.get(), &s);
  s.q._buffer = nullptr;
  s.rgb._buffer = nullptr;
  if (rc != DDS_RETCODE_OK) return ddsError("vision observation: write " + cfg_.topic, rc);
  ++published_;
  return {};
}

uint32_t VisionObservationPublisher::matchedReaders() const {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(writer_.get(), &st) != DDS_RETCODE_OK) return 0;
  return st.current_count;
}

// ---- features -----------------------------------------------------------------------------

const char* toString(FeatureReject r) {
  switch (r) {
    case FeatureReject::kNone:
      return "none";
    case FeatureReject::kWrongRobot:
      return "wrong_robot";
    case FeatureReject::kBadIdentity:
      return "bad_identity";
    case FeatureReject::kDimMismatch:
      return "dim_mismatch";
    case FeatureReject::kBadTokens:
      return "bad_tokens";
    case FeatureReject::kWrongLength:
      return "wrong_length";
    case FeatureReject::kBadMask:
      return "bad_mask";
    case FeatureReject::kSeqNotIncreasing:
      return "seq_not_increasing";
    case FeatureReject::kNonFinite:
      return "non_finite";
  }
  return "?";
}

uint64_t VisionFeatureCounters::rejectedTotal() const {
  uint64_t n = 0;
  for (uint64_t r : rejected)
    n += r;
  return n;
}

FeatureReject checkFeatureFrame(const drift_msg_FeatureFrame& f, const VisionFeatureLimits& lim,
                                uint64_t last_seq, int64_t now_ns) {
  if (!lim.robot.empty() && std::strncmp(f.robot, lim.robot.c_str(), sizeof(f.robot)) != 0) {
    return FeatureReject::kWrongRobot;
  }
  if (f.obs_frame_seq._length == 0 || f.obs_frame_seq._length > kVisionMaxObsFrames ||
      f.obs_capture_ns <= 0 || f.obs_capture_ns > now_ns) {
    return FeatureReject::kBadIdentity;
  }
  if (f.dim != lim.dim) return FeatureReject::kDimMismatch;
  if (f.tokens == 0 || f.tokens > lim.max_tokens) return FeatureReject::kBadTokens;
  if (uint64_t{f.data._length} != uint64_t{f.tokens} * f.dim) return FeatureReject::kWrongLength;
  if (f.is_image._length != f.tokens || f.valid._length != f.tokens) {
    return FeatureReject::kBadMask;
  }
  for (uint32_t i = 0; i < f.tokens; ++i) {
    if (f.is_image._buffer[i] > 1 || f.valid._buffer[i] > 1) return FeatureReject::kBadMask;
  }
  if (f.feature_seq <= last_seq) return FeatureReject::kSeqNotIncreasing;
  for (uint32_t i = 0; i < f.data._length; ++i) {
    if (!std::isfinite(f.data._buffer[i])) return FeatureReject::kNonFinite;
  }
  return FeatureReject::kNone;
}

Result<std::unique_ptr<VisionFeatureSubscriber>> VisionFeatureSubscriber::create(
    Participant& participant, const VisionFeatureSubscriberConfig& cfg) {
  const VisionFeatureLimits& lim = cfg.limits;
  if (lim.dim == 0 || lim.max_tokens == 0 || lim.max_tokens > kVisionMaxTokens ||
      uint64_t{lim.dim} * lim.max_tokens > kVisionMaxFeatureFloats) {
    return makeError(
        "vision features: need dim > 0 and 0 < max_tokens <= " + std::to_string(kVisionMaxTokens) +
        " with max_tokens * dim <= " + std::to_string(kVisionMaxFeatureFloats) + " (got dim " +
        std::to_string(lim.dim) + ", max_tokens " + std::to_string(lim.max_tokens) + ")");
  }
  if (lim.robot.size() > kVisionMaxNameChars) {
    return makeError("vision features: robot name over " + std::to_string(kVisionMaxNameChars) +
                     " characters");
  }
  std::unique_ptr<VisionFeatureSubscriber> s(new VisionFeatureSubscriber());
  s->cfg_ = cfg;
  auto t = participant.topic(&drift_msg_FeatureFrame_desc, cfg.topic);
  if (!t) return makeError("vision features: " + t.error());
  s->topic_ = std::move(t.value());
  auto r = participant.reader(s->topic_, cfg.qos);
  if (!r) return makeError("vision features: topic '" + cfg.topic + "': " + r.error());
  s->reader_ = std::move(r.value());
  const dds_entity_t ws = dds_create_waitset(participant.get());
  if (ws < 0) return ddsError("vision features: dds_create_waitset", ws);
  s->waitset_ = Entity(ws);
  const dds_entity_t rc = dds_create_readcondition(s->reader_.get(), DDS_ANY_STATE);
  if (rc < 0) return ddsError("vision features: dds_create_readcondition", rc);
  s->read_cond_ = Entity(rc);
  const dds_entity_t gc = dds_create_guardcondition(participant.get());
  if (gc < 0) return ddsError("vision features: dds_create_guardcondition", gc);
  s->stop_cond_ = Entity(gc);
  if (dds_return_t e = dds_waitset_attach(ws, rc, 0); e != DDS_RETCODE_OK) {
    return ddsError("vision features: dds_waitset_attach", e);
  }
  if (dds_return_t e = dds_waitset_attach(ws, gc, 1); e != DDS_RETCODE_OK) {
    return ddsError("vision features: dds_waitset_attach", e);
  }
  const size_t floats = size_t{lim.max_tokens} * lim.dim;
  s->scratch_.data.reserve(floats);
  s->scratch_.is_image.reserve(lim.max_tokens);
  s->scratch_.valid.reserve(lim.max_tokens);
  return s;
}

VisionFeatureSubscriber::~VisionFeatureSubscriber() {
  stop();
  waitset_.reset();
  read_cond_.reset();
  stop_cond_.reset();
  reader_.reset();
  topic_.reset();
}

bool VisionFeatureSubscriber::poll(FeatureIn& out) {
  constexpr int kBatch = 8;
  bool got = false;
  for (;;) {
    void* buf[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = dds_take(reader_.get(), buf, info, kBatch, kBatch);
    if (n <= 0) break;
    const int64_t now = base::monotonicNs();
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      count(received_);
      const auto& f = *static_cast<const drift_msg_FeatureFrame*>(buf[i]);
      if (info[i].publication_handle != writer_) {
        // A new backbone (or a restarted one): its sequence starts again.
        if (writer_ != 0) count(writer_changes_);
        writer_ = info[i].publication_handle;
        last_seq_ = 0;
      }
      const FeatureReject why = checkFeatureFrame(f, cfg_.limits, last_seq_, now);
      if (why != FeatureReject::kNone) {
        count(rejected_[static_cast<size_t>(why)]);
        continue;
      }
      if (got) count(superseded_);
      last_seq_ = f.feature_seq;
      out.feature_seq = f.feature_seq;
      out.obs_frames = f.obs_frame_seq._length;
      out.obs_frame_seq.fill(0);
      std::memcpy(out.obs_frame_seq.data(), f.obs_frame_seq._buffer,
                  f.obs_frame_seq._length * sizeof(uint64_t));
      out.obs_capture_ns = f.obs_capture_ns;
      out.obs_step = f.obs_step;
      out.obs_state_ns = f.obs_state_ns;
      out.tokens = f.tokens;
      out.dim = f.dim;
      out.data.assign(f.data._buffer, f.data._buffer + f.data._length);
      out.is_image.assign(f.is_image._buffer, f.is_image._buffer + f.tokens);
      out.valid.assign(f.valid._buffer, f.valid._buffer + f.tokens);
      out.received_ns = now;
      got = true;
    }
    dds_return_loan(reader_.get(), buf, n);
    if (n < kBatch) break;
  }
  if (got) count(delivered_);
  return got;
}

bool VisionFeatureSubscriber::waitAndPoll(FeatureIn& out, int64_t timeout_ns) {
  if (poll(out)) return true;
  dds_attach_t trig[2];
  if (dds_waitset_wait(waitset_.get(), trig, 2, timeout_ns) <= 0) return false;
  return poll(out);
}

Result<void> VisionFeatureSubscriber::start(std::function<void(const FeatureIn&)> on_features) {
  if (thread_.joinable()) return makeError("vision features: subscriber thread already running");
  stopping_.store(false, std::memory_order_relaxed);
  dds_set_guardcondition(stop_cond_.get(), false);
  thread_ = std::thread([this, cb = std::move(on_features)] {
    while (!stopping_.load(std::memory_order_relaxed)) {
      if (waitAndPoll(scratch_, DDS_MSECS(100))) cb(scratch_);
    }
  });
  return {};
}

void VisionFeatureSubscriber::stop() {
  if (!thread_.joinable()) return;
  stopping_.store(true, std::memory_order_relaxed);
  dds_set_guardcondition(stop_cond_.get(), true);
  thread_.join();
}

VisionFeatureCounters VisionFeatureSubscriber::counters() const {
  VisionFeatureCounters c;
  c.received = received_.load(std::memory_order_relaxed);
  c.delivered = delivered_.load(std::memory_order_relaxed);
  c.superseded = superseded_.load(std::memory_order_relaxed);
  c.writer_changes = writer_changes_.load(std::memory_order_relaxed);
  for (size_t i = 0; i < kFeatureRejectCount; ++i)
    c.rejected[i] = rejected_[i].load(std::memory_order_relaxed);
  return c;
}

uint32_t VisionFeatureSubscriber::matchedWriters() const {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(reader_.get(), &st) != DDS_RETCODE_OK) return 0;
  return st.current_count;
}

}  // namespace drift::comms::dds
