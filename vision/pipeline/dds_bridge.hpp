#pragma once
// DdsVisionBridge (`policy.features.source: dds`): the robot PC's side of a backbone on another
// host. One non-RT thread publishes every new camera frame of the observation board as an
// ObservationFrame (with its paired state and step, robot clock); the feature subscriber's
// thread validates each FeatureFrame the backbone sends back (comms/dds/vision_topics) and
// writes it to the feature board, where driftd's inference worker takes it like any other
// source (its freshness is judged there, against this host's clock: the features echo the
// observation's robot-clock stamps). Runs in drift-vision. docs/dds.md "Features over DDS",
// docs/vision.md.
//
// Thread contract: create/start/stop/statsJson from drift-vision's main thread. The boards
// outlive the bridge.

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "comms/dds/participant.hpp"
#include "comms/dds/vision_topics.hpp"
#include "policy/features/feature_config.hpp"
#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift::vision {

class DdsVisionBridge {
 public:
  // `cameras`: the names of the observation board's cameras, in board order.
  static Result<std::unique_ptr<DdsVisionBridge>> create(const policy::FeatureSourceConfig& f,
                                                         const ObservationBoard& obs,
                                                         FeatureBoard& feat,
                                                         std::vector<std::string> cameras);
  ~DdsVisionBridge();
  DdsVisionBridge(const DdsVisionBridge&) = delete;
  DdsVisionBridge& operator=(const DdsVisionBridge&) = delete;

  Result<void> start();
  void stop();
  std::string statsJson() const;

 private:
  DdsVisionBridge(const policy::FeatureSourceConfig& f, const ObservationBoard& obs,
                  FeatureBoard& feat, std::vector<std::string> cameras)
      : f_(f), obs_(obs), feat_(feat), cameras_(std::move(cameras)) {}
  void publishLoop();
  void onFeatures(const comms::dds::FeatureIn& in);

  policy::FeatureSourceConfig f_;
  const ObservationBoard& obs_;
  FeatureBoard& feat_;
  std::vector<std::string> cameras_;
  std::unique_ptr<comms::dds::Participant> participant_;
  std::unique_ptr<comms::dds::VisionObservationPublisher> pub_;
  std::unique_ptr<comms::dds::VisionFeatureSubscriber> sub_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;  // guarded by mu_
  std::vector<uint8_t> px_;
  // Relaxed counters for the report.
  std::atomic<uint64_t> frames_published_{0}, publish_errors_{0}, features_written_{0},
      board_refused_{0};
};

}  // namespace drift::vision
