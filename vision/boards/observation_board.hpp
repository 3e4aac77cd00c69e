#pragma once
// ObservationBoard: the daemon's latest camera frames, each with the robot state and action
// step it was paired with, and the task instruction, in one shm segment (issue 8). Read by
// backbone processes (tools/drift_vision.py) and by the in-process built-in encoder.
//
// Per camera a latest-value slot with two buffers, each with its own seqlock generation. The
// writer fills the buffer that `latest` does not name and then publishes it, so a reader
// copying a frame only retries when the writer has lapped it twice (finished the other
// buffer and started on this one again) — never just because a new frame arrived.
//
// Thread contract:
//   - beginWrite(cam)/commitWrite(cam): one writer thread per camera (the capture thread of
//     that camera); different cameras may be written concurrently. Allocation-free.
//   - writeInstruction(): one thread at a time (the daemon's supervisor). beat(): the daemon.
//   - readLatest()/readInstruction()/latestFrameSeq(): any number of threads and processes,
//     concurrently with the writers; bounded (kReadAttempts), allocation-free (readInstruction
//     allocates only if `out` has less than kInstructionCapacity reserved).
// Layout byte by byte: docs/vision_boards.md.

#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "config/config.hpp"
#include "vision/boards/board_common.hpp"

namespace drift::vision {

inline constexpr uint32_t kMaxCameras = 8;
inline constexpr uint32_t kCameraNameBytes = 32;  // up to 31 characters + NUL
inline constexpr uint32_t kInstructionCapacity = 256;
inline constexpr uint32_t kObsChannels = 3;  // u8 RGB, HWC
inline constexpr uint32_t kObsMaxJoints = config::kMaxJoints;
inline constexpr uint32_t kMaxImageSide = 4096;

struct ObservationBoardSpec {
  std::vector<std::string> cameras;  // 1..kMaxCameras names, 1..31 chars, unique
  uint32_t width = 0;                // one size for all cameras
  uint32_t height = 0;
  uint32_t joints = 0;  // <= config::kMaxJoints
};

struct ObservationMeta {
  uint64_t frame_seq = 0;  // per camera, 1, 2, ...; assigned by commitWrite
  int64_t capture_ns = 0;  // CLOCK_MONOTONIC at capture
  int64_t step = 0;        // action step at capture
  int64_t state_ns = 0;    // stamp of the paired robot state
  uint32_t joints = 0;     // entries of q in use (<= the board's joints)
  uint32_t width = 0;      // filled by commitWrite from the board's geometry
  uint32_t height = 0;
  std::array<double, kObsMaxJoints> q{};  // paired measured joint positions
};

// --- shm layout (layout version kBoardLayoutVersion) ---

struct ObsHeader {
  BoardPrefix prefix;             // 0
  uint32_t cameras;               // 64
  uint32_t width;                 // 68
  uint32_t height;                // 72
  uint32_t channels;              // 76 (= 3)
  uint32_t joints;                // 80
  uint32_t instruction_capacity;  // 84 (= 256)
  uint32_t max_joints;            // 88 (= length of q in every buffer, 64)
  uint32_t reserved0;             // 92
  uint64_t pixel_bytes;           // 96 = width * height * 3
  uint64_t instruction_offset;    // 104
  uint64_t cameras_offset;        // 112
  uint64_t camera_stride;         // 120
  uint64_t buffer_offset;         // 128: buffer 0 from the camera block's start
  uint64_t buffer_stride;         // 136: buffer 1 = buffer_offset + buffer_stride
  uint64_t pixels_offset;         // 144: from a buffer's start
  uint64_t reserved1[5];          // 152
  // heartbeat_ns: CLOCK_MONOTONIC of the daemon's last beat(); relaxed (liveness only).
  alignas(kBoardCacheLine) std::atomic<int64_t> heartbeat_ns;  // 192
  uint64_t reserved2[7];                                       // 200
  char camera_names[kMaxCameras][kCameraNameBytes];            // 256, NUL-terminated
};

struct alignas(kBoardCacheLine) ObsInstructionBlock {
  // gen: seqlock generation, odd while the instruction is being written (relaxed store by
  // the writer, then release stores of the fields; even with release when done).
  std::atomic<uint64_t> gen;              // 0
  std::atomic<uint64_t> instruction_seq;  // 8: 1, 2, ... per writeInstruction (release)
  std::atomic<uint32_t> length;           // 16: bytes of text (release)
  uint32_t reserved0;
  uint64_t reserved1[5];
  std::atomic<uint64_t> text[kInstructionCapacity / 8];  // 64: UTF-8 bytes (release words)
};

struct alignas(kBoardCacheLine) ObsCameraControl {
  // latest = frame_seq << 1 | buffer, 0 = nothing committed. Release store by the camera's
  // writer after the buffer's even generation; acquire load by readers.
  std::atomic<uint64_t> latest;  // 0
};

struct ObsBufferHeader {
  // gen: seqlock generation of this buffer, odd while it is written (relaxed odd store, then
  // release stores of every field and pixel word, then even with release).
  std::atomic<uint64_t> gen;             // 0
  std::atomic<uint64_t> frame_seq;       // 8
  std::atomic<int64_t> capture_ns;       // 16
  std::atomic<int64_t> step;             // 24
  std::atomic<int64_t> state_ns;         // 32
  std::atomic<uint32_t> joints;          // 40
  std::atomic<uint32_t> width;           // 44
  std::atomic<uint32_t> height;          // 48
  std::atomic<uint32_t> channels;        // 52
  uint64_t reserved;                     // 56
  std::atomic<double> q[kObsMaxJoints];  // 64; pixels follow at pixels_offset (= 576)
};

static_assert(sizeof(ObsHeader) == 512, "ObsHeader layout changed: bump kBoardLayoutVersion");
static_assert(offsetof(ObsHeader, cameras) == 64);
static_assert(offsetof(ObsHeader, pixel_bytes) == 96);
static_assert(offsetof(ObsHeader, pixels_offset) == 144);
static_assert(offsetof(ObsHeader, heartbeat_ns) == 192);
static_assert(offsetof(ObsHeader, camera_names) == 256);
static_assert(sizeof(ObsInstructionBlock) == 320);
static_assert(offsetof(ObsInstructionBlock, text) == 64);
static_assert(sizeof(ObsCameraControl) == 64);
static_assert(sizeof(ObsBufferHeader) == 576);
static_assert(offsetof(ObsBufferHeader, joints) == 40);
static_assert(offsetof(ObsBufferHeader, q) == 64);

struct ObsLayout {
  uint64_t pixel_bytes, instruction_offset, cameras_offset, camera_stride, buffer_offset,
      buffer_stride, pixels_offset, total_bytes, hash;
};
ObsLayout computeObsLayout(uint32_t cameras, uint32_t width, uint32_t height, uint32_t joints);

class ObservationBoard {
 public:
  static Result<ObservationBoard> create(const std::string& name, const ObservationBoardSpec& spec,
                                         const BoardCreateOptions& opts = {});
  // `expected` (optional): cameras (names and order), width, height and joints must match.
  static Result<ObservationBoard> open(const std::string& name,
                                       BoardAccess access = BoardAccess::kRead,
                                       const ObservationBoardSpec* expected = nullptr);
  // Process-private board (shared across fork()), for tests and in-process use.
  static Result<ObservationBoard> createAnonymous(const ObservationBoardSpec& spec);

  ObservationBoard(ObservationBoard&&) noexcept = default;
  ObservationBoard& operator=(ObservationBoard&&) noexcept = default;
  ObservationBoard(const ObservationBoard&) = delete;
  ObservationBoard& operator=(const ObservationBoard&) = delete;

  // --- writer (one thread per camera) ---
  // The camera's back buffer (width * height * 3 bytes, RGB HWC), private to this process:
  // fill it, then commitWrite(). Empty if `cam` is out of range or the board is read-only.
  std::span<uint8_t> beginWrite(uint32_t cam) noexcept;
  // Publishes the back buffer with `meta` (frame_seq, width, height are filled in here).
  // Returns the frame_seq assigned, 0 if refused (cam out of range, read-only board,
  // meta.joints > joints()). Copies the pixels into shm as release words. RT-safe.
  uint64_t commitWrite(uint32_t cam, const ObservationMeta& meta) noexcept;
  // kBadArgument if longer than kInstructionCapacity or the board is read-only.
  BoardStatus writeInstruction(std::string_view text) noexcept;
  void beat(int64_t now_ns) noexcept;

  // --- readers (any thread/process) ---
  // Copies camera `cam`'s latest frame: meta, and the pixels if `pixels` is not empty (it
  // must then hold at least pixelBytes()). kOk / kEmpty / kBusy / kCorrupt / kBadArgument.
  BoardStatus readLatest(uint32_t cam, ObservationMeta& meta,
                         std::span<uint8_t> pixels) const noexcept;
  BoardStatus readInstruction(std::string& out, uint64_t* instruction_seq = nullptr) const;
  uint64_t latestFrameSeq(uint32_t cam) const noexcept;  // 0 = none (or cam out of range)
  uint64_t instructionSeq() const noexcept;
  int64_t heartbeatNs() const noexcept;

  uint32_t cameras() const { return static_cast<uint32_t>(names_.size()); }
  const std::string& cameraName(uint32_t cam) const { return names_.at(cam); }
  int cameraIndex(std::string_view name) const;  // -1 if unknown
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  uint32_t joints() const { return joints_; }
  size_t pixelBytes() const { return static_cast<size_t>(lay_.pixel_bytes); }
  const std::string& name() const { return map_.name(); }
  size_t bytes() const { return map_.size(); }
  bool writable() const { return map_.writable(); }
  // The raw mapping (tests write malformed contents through it).
  char* rawBase() const { return map_.base(); }

 private:
  ObservationBoard(BoardMapping m, std::vector<std::string> names, uint32_t w, uint32_t h,
                   uint32_t j, const ObsLayout& lay);
  static Result<ObservationBoard> initialise(BoardMapping m, const ObservationBoardSpec& spec);
  ObsHeader* header() const { return reinterpret_cast<ObsHeader*>(map_.base()); }  // NOLINT
  ObsInstructionBlock* instruction() const;
  ObsCameraControl* control(uint32_t cam) const;
  ObsBufferHeader* buffer(uint32_t cam, uint64_t b) const;
  std::atomic<uint64_t>* pixelWords(ObsBufferHeader* buf) const;

  BoardMapping map_;
  std::vector<std::string> names_;
  uint32_t width_ = 0;
  uint32_t height_ = 0;
  uint32_t joints_ = 0;
  ObsLayout lay_{};  // geometry validated at setup; never re-read from shm
  std::vector<std::vector<uint8_t>> staging_;  // per camera back buffer (writable boards)
};

Result<void> checkObservationSpec(const ObservationBoardSpec& spec);

}  // namespace drift::vision
