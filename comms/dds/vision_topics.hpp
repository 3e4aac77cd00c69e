#pragma once
// Observations to and features from a remote vision-language backbone over DDS (issue 8,
// `policy.features.source: dds`; wire types in idl/drift_vision.idl, docs/dds.md "Features over
// DDS"):
//
//   daemon  VisionObservationPublisher ── <prefix>/observation (ObservationFrame) ──► backbone
//   daemon  VisionFeatureSubscriber    ◄── <prefix>/features   (FeatureFrame)     ── backbone
//
// The backbone echoes the identity of the observation it encoded (frame_seq of each frame, the
// robot-clock capture_ns, step and state_ns) so the daemon can judge the features' age with its
// own clock; the backbone's clock never appears on the wire.
//
// Neither class depends on rt/ or policy/: the caller copies FeatureIn into its feature board.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "base/result.hpp"
#include "comms/dds/participant.hpp"
#include "comms/dds/qos.hpp"

struct drift_msg_ObservationFrame;
struct drift_msg_FeatureFrame;

namespace drift::comms::dds {

// Wire bounds (idl/drift_vision.idl; static_assert'ed against the generated header).
inline constexpr uint32_t kVisionMaxJoints = 64;
inline constexpr uint32_t kVisionMaxImageBytes = 1920 * 1080 * 3;
inline constexpr uint32_t kVisionMaxObsFrames = 8;
inline constexpr uint32_t kVisionMaxTokens = 1024;
inline constexpr uint32_t kVisionMaxFeatureFloats = 1024 * 4096;
inline constexpr size_t kVisionMaxNameChars = 64;
inline constexpr size_t kVisionMaxInstructionChars = 1024;

inline constexpr const char* kVisionDefaultPrefix = "rt/drift/vision";

struct VisionTopicNames {
  std::string observation;  // <prefix>/observation
  std::string features;     // <prefix>/features
};
VisionTopicNames visionTopicNames(std::string_view prefix = kVisionDefaultPrefix);

// Observations: best-effort keep-last 1 (per camera: the topic is keyed by camera). A late
// frame is worth nothing, and a reliable writer would make the daemon resend megabytes of old
// pixels instead of sending the next frame.
QosSpec defaultObservationQos();
// Features: reliable keep-last 1. Rare (one per backbone pass) and large (hundreds of kB to
// MB, hundreds of fragments): best effort would drop the whole sample on one lost fragment;
// reliable repairs it, and keep-last 1 still lets a newer frame replace an unsent one.
QosSpec defaultFeatureQos();

// One camera frame as the daemon hands it over. Views into the caller's buffers: publish()
// serializes them before it returns and keeps no reference.
struct ObservationIn {
  std::string_view robot;
  uint32_t camera = 0;
  std::string_view camera_name;
  uint64_t frame_seq = 0;  // per camera, from 1
  int64_t capture_ns = 0;  // CLOCK_MONOTONIC at capture
  int64_t step = 0;        // action step the frame is paired with
  int64_t state_ns = 0;    // CLOCK_MONOTONIC of the paired robot state
  std::span<const double> q;
  uint32_t width = 0;
  uint32_t height = 0;
  std::span<const uint8_t> rgb;  // u8 RGB HWC, width * height * 3 bytes
  std::string_view instruction;
  uint64_t instruction_seq = 0;
};

struct VisionObservationPublisherConfig {
  std::string topic = visionTopicNames().observation;
  QosSpec qos = defaultObservationQos();
};

// Thread contract: create and publish() from one non-RT thread (dds_write serializes the
// image; never call it on the RT executor). The participant must outlive the publisher.
class VisionObservationPublisher {
 public:
  static Result<std::unique_ptr<VisionObservationPublisher>> create(
      Participant& participant, const VisionObservationPublisherConfig& cfg = {});
  ~VisionObservationPublisher();
  VisionObservationPublisher(const VisionObservationPublisher&) = delete;
  VisionObservationPublisher& operator=(const VisionObservationPublisher&) = delete;

  // Fails (nothing written) on rgb.size() != width*height*3, sizes over the wire bounds, names
  // or instruction too long, or a DDS write error. Allocates nothing: the sample points into
  // the caller's spans.
  Result<void> publish(const ObservationIn& obs);

  uint64_t published() const { return published_; }
  uint32_t matchedReaders() const;  // backbones currently subscribed

 private:
  VisionObservationPublisher();
  VisionObservationPublisherConfig cfg_;
  Entity topic_, writer_;
  std::unique_ptr<drift_msg_ObservationFrame> sample_;  // reused (its strings are arrays)
  uint64_t published_ = 0;
};

// A validated FeatureFrame. Vectors keep their capacity across poll() calls.
struct FeatureIn {
  uint64_t feature_seq = 0;
  uint32_t obs_frames = 0;  // entries used in obs_frame_seq
  std::array<uint64_t, kVisionMaxObsFrames> obs_frame_seq{};
  int64_t obs_capture_ns = 0;  // robot clock, as published in ObservationFrame.capture_ns
  int64_t obs_step = 0;
  int64_t obs_state_ns = 0;
  uint32_t tokens = 0;
  uint32_t dim = 0;
  std::vector<float> data;        // [tokens, dim] row-major
  std::vector<uint8_t> is_image;  // [tokens], 0/1
  std::vector<uint8_t> valid;     // [tokens], 0/1
  int64_t received_ns = 0;        // CLOCK_MONOTONIC when this process took it
};

enum class FeatureReject : uint8_t {
  kNone = 0,
  kWrongRobot,        // robot != configured robot (when one is configured)
  kBadIdentity,       // obs_frame_seq count 0 or > 8, obs_capture_ns <= 0 or in the future
  kDimMismatch,       // dim != expected D_vl
  kBadTokens,         // tokens 0 or > max_tokens
  kWrongLength,       // data length != tokens * dim
  kBadMask,           // is_image / valid length != tokens, or an entry not 0/1
  kSeqNotIncreasing,  // feature_seq <= last accepted from the same writer
  kNonFinite,         // NaN or Inf in data
};
inline constexpr size_t kFeatureRejectCount = 9;
const char* toString(FeatureReject r);

struct VisionFeatureLimits {
  uint32_t dim = 0;           // expected D_vl (required, > 0)
  uint32_t max_tokens = 256;  // S_max of the feature board
  std::string robot;          // accept only features for this robot; empty = any
};

// Checks one received FeatureFrame against the limits; `last_seq` is the last accepted
// feature_seq of its writer (0 = none), `now_ns` this host's CLOCK_MONOTONIC. Pure function
// (the subscriber uses it; tests call it for frames the wire bounds would not let through).
FeatureReject checkFeatureFrame(const drift_msg_FeatureFrame& f, const VisionFeatureLimits& lim,
                                uint64_t last_seq, int64_t now_ns);

struct VisionFeatureSubscriberConfig {
  std::string topic = visionTopicNames().features;
  QosSpec qos = defaultFeatureQos();
  VisionFeatureLimits limits;
};

struct VisionFeatureCounters {
  uint64_t received = 0;        // valid samples taken
  uint64_t delivered = 0;       // accepted and handed out
  uint64_t superseded = 0;      // accepted, but a newer one in the same take replaced it
  uint64_t writer_changes = 0;  // features from a new backbone writer (its seq restarts)
  std::array<uint64_t, kFeatureRejectCount> rejected{};  // by FeatureReject
  uint64_t rejectedTotal() const;
};

// Thread contract: poll() / waitAndPoll() from one non-RT thread at a time, or start() a
// thread that does it; counters() from any thread. The participant must outlive it.
class VisionFeatureSubscriber {
 public:
  static Result<std::unique_ptr<VisionFeatureSubscriber>> create(
      Participant& participant, const VisionFeatureSubscriberConfig& cfg);
  ~VisionFeatureSubscriber();  // stops the thread of start()
  VisionFeatureSubscriber(const VisionFeatureSubscriber&) = delete;
  VisionFeatureSubscriber& operator=(const VisionFeatureSubscriber&) = delete;

  // Takes every sample waiting, validates each in order (counting rejections) and copies the
  // newest accepted one into `out`. True when `out` got a new frame. Never blocks.
  bool poll(FeatureIn& out);
  // Waits up to timeout_ns for data, then poll().
  bool waitAndPoll(FeatureIn& out, int64_t timeout_ns);

  // Runs waitAndPoll() on an own thread and calls `on_features` (on that thread) with each
  // delivered frame. At most one thread; stop() (or the destructor) joins it.
  Result<void> start(std::function<void(const FeatureIn&)> on_features);
  void stop();

  VisionFeatureCounters counters() const;
  uint32_t matchedWriters() const;  // backbones currently publishing to us

 private:
  VisionFeatureSubscriber() = default;
  void count(std::atomic<uint64_t>& c) { c.fetch_add(1, std::memory_order_relaxed); }

  VisionFeatureSubscriberConfig cfg_;
  Entity topic_, reader_, waitset_, read_cond_, stop_cond_;
  uint64_t last_seq_ = 0;             // poll thread only
  dds_instance_handle_t writer_ = 0;  // publication handle of the last accepted writer
  FeatureIn scratch_;                 // start(): the thread's frame
  std::thread thread_;
  // All counters relaxed: independent statistics read by counters(), no data published.
  std::atomic<uint64_t> received_{0}, delivered_{0}, superseded_{0}, writer_changes_{0};
  std::array<std::atomic<uint64_t>, kFeatureRejectCount> rejected_{};
  // Relaxed: the flag only ends the thread's loop; the guard condition wakes it.
  std::atomic<bool> stopping_{false};
};

}  // namespace drift::comms::dds
