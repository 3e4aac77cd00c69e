#include "vision/pipeline/dds_bridge.hpp"

#include <pthread.h>

#include <chrono>
#include <cstdio>

namespace drift::vision {

Result<std::unique_ptr<DdsVisionBridge>> DdsVisionBridge::create(
    const policy::FeatureSourceConfig& f, const ObservationBoard& obs, FeatureBoard& feat,
    std::vector<std::string> cameras) {
  std::unique_ptr<DdsVisionBridge> b(new DdsVisionBridge(f, obs, feat, std::move(cameras)));
  comms::dds::ParticipantConfig pc;
  pc.domain_id = f.dds.domain;
  pc.config_file = f.dds.cyclonedds_config;
  auto p = comms::dds::Participant::create(pc);
  if (!p) return makeError("policy.features.dds: " + p.error());
  b->participant_ = std::move(p.value());
  const comms::dds::VisionTopicNames names = comms::dds::visionTopicNames(f.dds.topic_prefix);
  comms::dds::VisionObservationPublisherConfig oc;
  oc.topic = names.observation;
  auto pub = comms::dds::VisionObservationPublisher::create(*b->participant_, oc);
  if (!pub) return makeError("policy.features.dds: " + pub.error());
  b->pub_ = std::move(pub.value());
  comms::dds::VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits.dim = feat.dim();
  sc.limits.max_tokens = feat.maxTokens();
  sc.limits.robot = f.dds.check_robot ? f.dds.robot : std::string();
  auto sub = comms::dds::VisionFeatureSubscriber::create(*b->participant_, sc);
  if (!sub) return makeError("policy.features.dds: " + sub.error());
  b->sub_ = std::move(sub.value());
  b->px_.resize(obs.pixelBytes());
  return b;
}

DdsVisionBridge::~DdsVisionBridge() {
  stop();
}

Result<void> DdsVisionBridge::start() {
  if (thread_.joinable()) return makeError("DDS vision bridge already started");
  auto r = sub_->start([this](const comms::dds::FeatureIn& in) { onFeatures(in); });
  if (!r) return makeError("policy.features.dds: " + r.error());
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this] { publishLoop(); });
  return {};
}

void DdsVisionBridge::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (sub_) sub_->stop();
}

void DdsVisionBridge::publishLoop() {
  pthread_setname_np(pthread_self(), "drift-ddsvision");
  const ObservationBoard& obs = obs_;
  std::vector<uint64_t> sent(obs.cameras(), 0);
  std::string instruction;
  uint64_t instruction_seq = 0;
  std::unique_lock<std::mutex> l(mu_);
  while (!stop_) {
    l.unlock();
    (void)obs.readInstruction(instruction, &instruction_seq);
    for (uint32_t c = 0; c < obs.cameras(); ++c) {
      ObservationMeta m;
      if (obs.readLatest(c, m, {}) != BoardStatus::kOk || m.frame_seq == sent[c]) continue;
      if (obs.readLatest(c, m, px_) != BoardStatus::kOk) continue;
      comms::dds::ObservationIn o;
      o.robot = f_.dds.robot;
      o.camera = c;
      o.camera_name = cameras_[c];
      o.frame_seq = m.frame_seq;
      o.capture_ns = m.capture_ns;
      o.step = m.step;
      o.state_ns = m.state_ns;
      o.q = std::span<const double>(m.q.data(), m.joints);
      o.width = m.width;
      o.height = m.height;
      o.rgb = px_;
      o.instruction = instruction;
      o.instruction_seq = instruction_seq;
      if (auto r = pub_->publish(o); r) {
        frames_published_.fetch_add(1, std::memory_order_relaxed);
      } else if (publish_errors_.fetch_add(1, std::memory_order_relaxed) < 5) {
        std::fprintf(stderr, "drift-vision: DDS observation publish: %s\n", r.error().c_str());
      }
      sent[c] = m.frame_seq;
    }
    l.lock();
    // Frames arrive at camera rate (tens of Hz): a 2 ms poll adds at most 2 ms of latency.
    cv_.wait_for(l, std::chrono::milliseconds(2), [this] { return stop_; });
  }
}

void DdsVisionBridge::onFeatures(const comms::dds::FeatureIn& in) {
  // Validated by the subscriber (sizes, masks, finiteness, identity); the board checks again.
  FeatureMeta m;
  m.feature_seq = 0;  // the board's own sequence: a restarted remote backbone restarts its seq
  m.n_cameras = in.obs_frames;
  for (uint32_t i = 0; i < in.obs_frames && i < m.obs_frame_seq.size(); ++i)
    m.obs_frame_seq[i] = in.obs_frame_seq[i];
  m.obs_capture_ns = in.obs_capture_ns;
  m.obs_step = in.obs_step;
  m.obs_state_ns = in.obs_state_ns;
  m.tokens = in.tokens;
  m.dim = in.dim;
  const BoardStatus st = feat_.write(m, in.data, in.is_image, in.valid);
  if (st == BoardStatus::kOk) {
    features_written_.fetch_add(1, std::memory_order_relaxed);
  } else {
    board_refused_.fetch_add(1, std::memory_order_relaxed);
  }
}

std::string DdsVisionBridge::statsJson() const {
  constexpr auto r = std::memory_order_relaxed;
  const comms::dds::VisionFeatureCounters c = sub_->counters();
  std::string o = "{\"frames_published\":" + std::to_string(frames_published_.load(r)) +
                  ",\"publish_errors\":" + std::to_string(publish_errors_.load(r)) +
                  ",\"features_received\":" + std::to_string(c.received) +
                  ",\"features_written\":" + std::to_string(features_written_.load(r)) +
                  ",\"board_refused\":" + std::to_string(board_refused_.load(r)) +
                  ",\"writer_changes\":" + std::to_string(c.writer_changes) +
                  ",\"matched_backbones\":" + std::to_string(sub_->matchedWriters()) +
                  ",\"rejected\":{";
  for (size_t i = 1; i < comms::dds::kFeatureRejectCount; ++i) {
    o += (i > 1 ? "," : "");
    o += "\"" + std::string(comms::dds::toString(static_cast<comms::dds::FeatureReject>(i))) +
         "\":" + std::to_string(c.rejected[i]);
  }
  return o + "}}";
}

}  // namespace drift::vision
