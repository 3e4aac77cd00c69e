#pragma once
// CameraRecorder: the observation board's camera frames (vision/boards, docs/vision_boards.md)
// into the episode's MCAP file, one channel per camera (`/drift/camera/<name>`), as Foxglove
// `foxglove.CompressedImage` JSON messages (JPEG, base64) with the frame's seq, capture stamp
// and the robot state it was paired with (docs/recording.md).
//
// The board's writers are drift-vision's capture threads or the MuJoCo HAL's render thread; this
// class is one more reader under the board's seqlock protocol, run by the recorder's writer
// thread: it never touches the RT thread and can only miss frames (counted), never slow a
// camera. The board is opened lazily (by name, read-only): the MuJoCo HAL creates it when it
// starts, after the recorder.
//
// Thread contract: the recorder's writer thread only (under the recorder's lock).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "config/config.hpp"
#include "record/mcap_writer.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift::record {

inline constexpr const char* kTopicCameraPrefix = "/drift/camera/";

struct CameraCounters {
  uint64_t frames = 0;   // written
  uint64_t bytes = 0;    // JPEG bytes written
  uint64_t dropped = 0;  // overwritten before read, unreadable (busy/corrupt), not encoded
  uint64_t skipped = 0;  // left out by recording.cameras.max_fps
};

class CameraRecorder {
 public:
  CameraRecorder(std::string board_name, const config::RecordingConfig& rc);

  // A new episode file: channels are added once the board is open.
  void beginEpisode();
  // Reads every camera's new frame (at most one per camera per call) and writes it. Tries to
  // open the board first (at most every 200 ms). An I/O error of the file is returned; board
  // trouble is only counted.
  Result<void> poll(McapWriter& w, int64_t now_ns);
  const CameraCounters& counters() const { return c_; }
  const std::string& boardName() const { return name_; }

 private:
  bool tryOpen(int64_t now_ns);
  Result<void> addChannels(McapWriter& w);

  std::string name_;
  int quality_;
  int64_t min_period_ns_;  // 0 = every frame
  std::optional<vision::ObservationBoard> board_;
  int64_t next_open_ns_ = 0;
  bool channels_ = false;  // added to the current episode's file
  std::vector<uint16_t> channel_;
  std::vector<uint64_t> last_seq_;     // per camera: last frame_seq handled this episode
  std::vector<int64_t> last_written_;  // per camera: capture_ns of the last frame written
  std::vector<uint8_t> pixels_;
  std::vector<uint8_t> jpeg_;
  std::string b64_;
  CameraCounters c_;
};

// RFC 4648 base64 (with padding), the encoding of the JSON schema's `bytes` fields.
void base64Encode(const uint8_t* data, size_t n, std::string& out);

}  // namespace drift::record
