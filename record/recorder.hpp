#pragma once
// Recorder: records what the executor did, one MCAP file per episode (docs/recording.md).
// As the executor's observer (rt/executor_observer.hpp) it copies, on the RT thread, each
// tick's state, command, chunk verdict and requests into one lock-free SPSC ring and each newly
// inspected chunk (its rows, copied under the slot's generation check) into another; a writer
// thread encodes them as JSON messages into the episode's MCAP file (record/mcap_writer.hpp).
// A full ring drops the record and counts it; the RT thread never waits.
//
// Episodes: start() (driftctl record start, or recording.autostart at activation) opens a new
// file, stop() drains the rings into it and closes it. Disk use is bounded by
// recording.max_file_bytes (the episode ends, counted as truncated) and recording.max_dir_bytes
// (a new episode is refused). Counters live in a shm block (record/record_status.hpp).
//
// Thread contract: create/start/stop/status from the supervisor thread; onActivate from the
// thread activating the executor; onTickFromRT/onTimingFromRT from the RT thread only.

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "base/shm_mapping.hpp"
#include "base/spsc_ring.hpp"
#include "config/config.hpp"
#include "record/mcap_writer.hpp"
#include "record/record_status.hpp"
#include "record/truth_channel.hpp"
#include "rt/executor_observer.hpp"
#include "rt/executor_snapshot.hpp"
#include "rt/shm_segment.hpp"

namespace drift::record {

inline constexpr uint32_t kCaptureValues = 8192;  // rows * dims of a chunk that can be captured

// One tick as the executor saw it (kind 0), or the periods the loop missed after it (kind 1).
struct TickRecord {
  uint64_t episode = 0;
  uint64_t tick = 0;
  int64_t k = 0;
  int64_t deadline_ns = 0;
  int64_t wake_ns = 0;
  uint64_t missed = 0;
  uint64_t epoch = 0;
  uint64_t current_seq = 0;
  uint64_t poll_seq = 0;
  uint64_t superseded_seq = 0;
  int64_t delay = 0;
  int64_t stamp_ns = 0;
  float seam_pos = 0.0f;
  float seam_slope = 0.0f;
  uint32_t joints = 0;
  uint32_t clamps = 0;
  uint32_t clamp_limits = 0;  // rt/safety_filter.hpp kClamp* bits
  uint32_t prefix_len = 0;
  uint32_t exec_offset = 0;
  uint8_t kind = 0;
  uint8_t read_status = 0;
  uint8_t write_status = 0;
  uint8_t cmd_mode = 0;
  uint8_t lifecycle = 0;
  uint8_t fault = 0;
  uint8_t poll_event = 0;
  uint8_t poll_reason = 0;
  uint8_t late = 0;
  uint8_t has_seam = 0;
  uint8_t took_estop = 0;
  uint8_t took_reset = 0;
  uint8_t saw_safe_stop = 0;
  std::array<double, config::kMaxJoints> position{}, velocity{}, effort{};
  std::array<double, config::kMaxJoints> cmd_position{}, cmd_velocity{}, cmd_effort{}, kp{}, kd{};
};

// A chunk as first inspected by the executor (or held when an episode started).
struct ChunkCapture {
  uint64_t episode = 0;
  uint64_t tick = 0;
  int64_t k = 0;
  int64_t wake_ns = 0;
  uint64_t seq = 0;
  uint64_t epoch = 0;       // the chunk's
  uint64_t exec_epoch = 0;  // the executor's on that tick
  int64_t start_step = 0;
  int64_t obs_step = 0;
  int64_t created_ns = 0;
  uint32_t slot = 0;
  uint32_t rows = 0;
  uint32_t dims = 0;
  uint32_t prefix_len = 0;
  uint32_t exec_offset = 0;
  uint32_t source = 0;
  uint8_t captured = 0;            // rows copied consistently
  uint8_t held_at_start = 0;       // the chunk the executor held when the episode started
  uint8_t candidate_at_start = 0;  // the chunk it had inspected but not adopted yet
  std::array<uint8_t, config::kMaxJoints> mask{};
  std::array<float, kCaptureValues> data{};
};

// The executor's state at the start of an episode (rt/executor_snapshot.hpp).
struct SnapshotRecord {
  uint64_t episode = 0;
  int64_t k = 0;
  int64_t wake_ns = 0;
  uint32_t joints = 0;
  rt::ExecutorSnapshot s{};
};

// Where a published chunk came from (the inference worker's provenance, docs/recording.md):
// joined with the chunk's /drift/chunk record by its seq.
struct ChunkProvenance {
  uint64_t chunk_seq = 0;
  int64_t k0 = 0;  // the step the request planned from
  int64_t obs_step = 0;
  uint64_t feature_seq = 0;     // the feature board's features it was computed from
  uint64_t obs_frame_seq0 = 0;  // their first camera's frame seq
  int64_t obs_capture_ns = 0;   // that frame's capture (CLOCK_MONOTONIC)
  int64_t obs_state_ns = 0;     // the robot state paired with the frame
  int64_t request_ns = 0;
  int64_t publish_ns = 0;
};
// The producer's most recent provenance records, oldest first (a bounded ring's copy).
using ProvenanceSource = std::function<std::vector<ChunkProvenance>()>;

class CameraRecorder;

class Recorder final : public rt::ExecutorObserver {
 public:
  // Creates the status block and the rings, reads the config file's text (stored in every
  // episode) and starts the writer thread. Non-RT.
  static Result<std::unique_ptr<Recorder>> create(const config::Config& cfg, rt::ShmSegment& seg);
  ~Recorder() override;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Non-RT. Opens a new episode file; its path. Refused while one is open or above the budget.
  Result<std::string> start(const std::string& why);
  // Non-RT. Drains and closes the open episode; its path.
  Result<std::string> stop(const std::string& why);
  RecorderStatus status() const { return readStatus(*block_); }
  // Non-RT, before activation. The observation board whose frames episodes record
  // (recording.cameras; ignored when disabled), and the inference worker's provenance.
  void setCameraBoard(const std::string& shm_name);
  void setProvenanceSource(ProvenanceSource src);
  // Non-RT, before activation (hal.type mujoco): records the scene's ground truth once per
  // action step on /drift/truth (record/truth_channel.hpp).
  void attachTruth(const hal::TruthBoard& board);

  void onActivate(const hal::RobotState& state, const hal::Command& hold, uint64_t epoch) override;
  void onTickFromRT(const rt::TickView& v) noexcept override;             // RT-safe
  void onTimingFromRT(uint64_t tick, uint64_t missed) noexcept override;  // RT-safe

 private:
  Recorder(const config::Config& cfg, rt::ShmSegment& seg);
  enum class Role : uint8_t { kInspected, kHeld, kCandidate };
  void captureFromRT(uint32_t slot, uint64_t seq, const rt::TickView& v, uint64_t ep,
                     Role role) noexcept;
  void startEpisodeFromRT(const rt::TickView& v, uint64_t ep, bool inspected) noexcept;
  void writerLoop();
  void drainLocked();           // mu_ held
  bool truncateIfFullLocked();  // mu_ held; true if it ended the episode
  Result<void> openLocked(const std::string& why);
  void finishLocked(const std::string& why, const std::string& note = "");
  void failLocked(const std::string& what);
  bool drainExtrasLocked();  // snapshots, provenance, camera frames; false if the file failed
  uint64_t dirBytes() const;

  const config::RecordingConfig rc_;
  const std::string config_path_;
  std::string config_text_;
  const uint32_t joints_;
  const double motor_hz_;
  const uint32_t ticks_per_step_;
  rt::ShmSegment& seg_;
  base::ShmMapping status_map_;
  RecorderStatusBlock* block_ = nullptr;
  base::SpscRing<TickRecord> ticks_;
  base::SpscRing<ChunkCapture> chunks_;
  base::SpscRing<SnapshotRecord> snapshots_;
  std::unique_ptr<TruthChannel> truth_;  // hal.type mujoco only

  // RT-thread state.
  TickRecord tick_rec_{};
  ChunkCapture capture_{};
  SnapshotRecord snapshot_{};
  uint64_t last_latest_ = 0;
  uint64_t last_ep_ = 0;
  uint64_t drops_ticks_ = 0;
  uint64_t drops_chunks_ = 0;
  uint64_t uncaptured_ = 0;
  uint64_t drops_snapshots_ = 0;

  // episode_: the episode the RT thread records into, 0 = none. Release-stored by start/stop
  // (after the file is open / before it is drained), acquire-loaded once per tick by the RT
  // thread. rt_seen_: the value the RT thread last acted on (release by RT, acquire by stop()),
  // so stop() knows no more records of the old episode are coming.
  std::atomic<uint64_t> episode_{0};
  std::atomic<uint64_t> rt_seen_{0};
  // Drop counters of the RT thread, published (relaxed, statistics) for the writer thread.
  std::atomic<uint64_t> rt_drops_ticks_{0};
  std::atomic<uint64_t> rt_drops_chunks_{0};
  std::atomic<uint64_t> rt_uncaptured_{0};
  std::atomic<uint64_t> rt_drops_snapshots_{0};

  // Writer side (mu_: the file and everything below).
  std::mutex mu_;
  std::optional<McapWriter> file_;
  uint64_t open_episode_ = 0;
  uint64_t next_episode_ = 1;
  uint16_t ch_tick_ = 0, ch_timing_ = 0, ch_chunk_ = 0, ch_chunk_event_ = 0, ch_event_ = 0,
           ch_activation_ = 0, ch_snapshot_ = 0, ch_provenance_ = 0;
  uint8_t prev_lifecycle_ = 0, prev_fault_ = 0;
  bool have_prev_ = false;
  TickRecord drain_tick_{};  // the writer's pop targets (too large for its stack)
  ChunkCapture drain_capture_{};
  SnapshotRecord drain_snapshot_{};
  std::unique_ptr<CameraRecorder> cameras_;
  ProvenanceSource provenance_;
  uint64_t last_provenance_seq_ = 0;  // this episode's last written
  std::optional<hal::RobotState> activation_state_;
  hal::Command activation_hold_{};
  uint64_t activation_epoch_ = 0;
  std::atomic<bool> stop_thread_{false};  // relaxed is enough: it only ends the writer loop
  std::thread thread_;
};

}  // namespace drift::record
