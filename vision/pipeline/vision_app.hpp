#pragma once
// VisionApp: the drift-vision process (docs/vision.md). Reads the same YAML as driftd
// (`cameras:`, `policy.features`, `queue.shm_name`), opens the boards driftd created and
// driftd's shm segment (read-only, for the StateBoard), and runs
//   - the cameras (one capture thread each), each frame paired with the robot state and action
//     step of its capture instant (ObservationWriter) on the observation board;
//   - for `source: builtin` the encoder thread (observation board -> feature board);
//   - for `source: dds` the bridge to a backbone on another host.
// For `source: shm` an external backbone writes the feature board; drift-vision only captures.
//
// driftd restarts are survived: when the boards' owner is gone or its heartbeat stops, every
// thread is stopped, the mappings are dropped and the boards are reopened with backoff.
//
// Thread contract: every member from the thread that owns the App (main), which must have
// SIGINT/SIGTERM blocked (drift_vision_main.cpp blocks them before any thread exists).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/features/feature_config.hpp"
#include "rt/shm_segment.hpp"
#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"
#include "vision/pipeline/builtin_source.hpp"
#include "vision/pipeline/dds_bridge.hpp"
#include "vision/pipeline/observation_writer.hpp"
#include "vision/sensors/camera.hpp"

namespace drift::vision {

// Async-signal-safe: records a SIGINT/SIGTERM that the kernel delivered to a thread which does
// not block it (a pool started by a library at load time, before main() could block the
// signals, e.g. OpenBLAS under OpenCV). run() stops on it as on one it waited for.
void noteShutdownSignal(int sig) noexcept;

struct VisionOptions {
  std::string config_path;
  std::string shm_name;     // overrides queue.shm_name (as driftd's --shm-name)
  double duration_s = 0.0;  // 0 = until SIGINT/SIGTERM
  std::string report_json;  // written at exit if not empty
  // A board whose heartbeat has not moved for this long belongs to a dead or hung driftd.
  double stale_heartbeat_s = 2.0;
};

class VisionApp {
 public:
  explicit VisionApp(VisionOptions opts) : opts_(std::move(opts)) {}
  ~VisionApp();
  VisionApp(const VisionApp&) = delete;
  VisionApp& operator=(const VisionApp&) = delete;

  // Loads and validates the config sections; connects to nothing yet. `nothing_to_do` is set
  // when policy.features.source is `sim` (no cameras in the vision path).
  Result<void> configure(bool& nothing_to_do);
  // Connects (with backoff), runs, reconnects; returns the exit code.
  int run();

 private:
  // One connection to one driftd instance: the mappings and every thread that uses them.
  struct Session {
    std::optional<rt::ShmSegment> seg;
    std::optional<ObservationBoard> obs;
    std::optional<FeatureBoard> feat;
    std::unique_ptr<ObservationWriter> writer;
    std::vector<std::unique_ptr<CameraCapture>> cams;
    std::unique_ptr<BuiltinFeatureSource> builtin;
    std::unique_ptr<DdsVisionBridge> dds;
    uint32_t owner_pid = 0;
    int64_t last_beat = 0;     // the board's heartbeat value last seen
    int64_t beat_seen_ns = 0;  // when it last moved (our clock)
  };
  Result<void> connect(int64_t now_ns);
  void disconnect(const std::string& why);
  // Why the current session's driftd is gone ("" while it is alive).
  std::string peerGone(int64_t now_ns);
  std::string sessionJson() const;
  Result<void> writeReport(double elapsed_s) const;
  void log(const std::string& line) const;

  VisionOptions opts_;
  config::Config cfg_;
  policy::FeatureSourceConfig f_;
  std::vector<CameraConfig> cams_cfg_;
  ObservationBoardSpec obs_spec_;
  std::unique_ptr<Session> s_;
  uint32_t connections_ = 0;
  uint32_t disconnections_ = 0;
  uint32_t connect_failures_ = 0;
  std::string last_connect_error_;
  std::string last_session_json_ = "null";  // stats of the previous session, for the report
};

}  // namespace drift::vision
