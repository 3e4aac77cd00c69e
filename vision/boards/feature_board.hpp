#pragma once
// FeatureBoard: the latest vision-language features of one backbone (an external process via
// tools/drift_vision.py, the built-in encoder thread, or the DDS bridge), read by the
// inference worker (issue 8). Tokens [S, D] float32 with an image/text mask and a validity
// mask, stamped with the observations they were computed from and a feature sequence number
// (the head keys its cached cross-attention K/V by it).
//
// One double-buffered seqlocked slot: the writer fills the buffer `latest` does not name and
// then publishes it; a reader only retries if the writer lapped it twice.
//
// Thread contract:
//   - write(): one writer at a time (one thread of one process; the daemon's config decides
//     which backbone writes). feature_seq continues from the board's latest across writer
//     restarts, so it never repeats on a board. Validates its input; allocation-free.
//   - read()/latestSeq(): any number of threads/processes (the inference worker), concurrent
//     with the writer; bounded (kReadAttempts); allocation-free. read() validates what it
//     copied: a broken writer's contents give kCorrupt / kNonFinite, never UB.
// Layout byte by byte: docs/vision_boards.md.

#include <array>
#include <span>
#include <string>

#include "vision/boards/board_common.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift::vision {

inline constexpr uint32_t kFeatureMaxCameras = 8;
inline constexpr uint32_t kMaxFeatureTokens = 8192;
inline constexpr uint32_t kMaxFeatureDim = 16384;

struct FeatureBoardSpec {
  uint32_t max_tokens = 0;  // S_max
  uint32_t dim = 0;         // D_vl
};

struct FeatureMeta {
  uint64_t feature_seq = 0;  // strictly increasing per board; 0 = none / "assign the next"
  uint32_t n_cameras = 0;    // entries of obs_frame_seq in use (<= 8)
  std::array<uint64_t, kFeatureMaxCameras> obs_frame_seq{};  // frame_seq of each camera used
  int64_t obs_capture_ns = 0;  // oldest capture time among the frames used
  int64_t obs_step = 0;        // action step of that (oldest) frame
  int64_t obs_state_ns = 0;    // stamp of the robot state paired with that frame
  int64_t written_ns = 0;      // CLOCK_MONOTONIC at write (0: filled by write())
  uint32_t tokens = 0;         // S, 1..S_max
  uint32_t dim = 0;            // = D_vl
  uint32_t writer_pid = 0;     // 0: filled by write()
};

// FeatureMeta stamped from the observations the features were computed from (frames[i] of
// camera i): obs_frame_seq per camera; capture, step and state of the oldest frame.
FeatureMeta featureMetaFrom(std::span<const ObservationMeta> frames);

// --- shm layout (layout version kBoardLayoutVersion) ---

struct FeatHeader {
  BoardPrefix prefix;        // 0
  uint32_t max_tokens;       // 64: S_max
  uint32_t dim;              // 68: D_vl
  uint32_t max_cameras;      // 72 (= 8)
  uint32_t reserved0;        // 76
  uint64_t buffers_offset;   // 80: buffer 0; buffer 1 = buffers_offset + buffer_stride
  uint64_t buffer_stride;    // 88
  uint64_t tokens_offset;    // 96: from a buffer's start (= 128)
  uint64_t is_image_offset;  // 104
  uint64_t valid_offset;     // 112
  uint64_t reserved1;        // 120
  // latest = feature_seq << 1 | buffer, 0 = nothing written. Release store by the writer
  // after the buffer's even generation; acquire load by readers.
  alignas(kBoardCacheLine) std::atomic<uint64_t> latest;  // 128
  uint64_t reserved2[7];
};

struct FeatBufferHeader {
  // gen: seqlock generation of this buffer, odd while it is written (relaxed odd store, then
  // release stores of every field and payload word, then even with release).
  std::atomic<uint64_t> gen;                                // 0
  std::atomic<uint64_t> feature_seq;                        // 8
  std::atomic<uint32_t> n_cameras;                          // 16
  std::atomic<uint32_t> tokens;                             // 20
  std::atomic<uint64_t> obs_frame_seq[kFeatureMaxCameras];  // 24
  std::atomic<int64_t> obs_capture_ns;                      // 88
  std::atomic<int64_t> obs_step;                            // 96
  std::atomic<int64_t> obs_state_ns;                        // 104
  std::atomic<int64_t> written_ns;                          // 112
  std::atomic<uint32_t> dim;                                // 120
  std::atomic<uint32_t> writer_pid;                         // 124
};

static_assert(sizeof(FeatHeader) == 192, "FeatHeader layout changed: bump kBoardLayoutVersion");
static_assert(offsetof(FeatHeader, max_tokens) == 64);
static_assert(offsetof(FeatHeader, valid_offset) == 112);
static_assert(offsetof(FeatHeader, latest) == 128);
static_assert(sizeof(FeatBufferHeader) == 128);
static_assert(offsetof(FeatBufferHeader, obs_frame_seq) == 24);
static_assert(offsetof(FeatBufferHeader, obs_capture_ns) == 88);
static_assert(offsetof(FeatBufferHeader, written_ns) == 112);
static_assert(offsetof(FeatBufferHeader, writer_pid) == 124);

struct FeatLayout {
  uint64_t buffers_offset, buffer_stride, tokens_offset, is_image_offset, valid_offset, total_bytes,
      hash;
};
FeatLayout computeFeatLayout(uint32_t max_tokens, uint32_t dim);

class FeatureBoard {
 public:
  static Result<FeatureBoard> create(const std::string& name, const FeatureBoardSpec& spec,
                                     const BoardCreateOptions& opts = {});
  // The external backbone opens with kWrite; the reader (inference worker) with kRead.
  // `expected` (optional): max_tokens and dim must match.
  static Result<FeatureBoard> open(const std::string& name, BoardAccess access = BoardAccess::kRead,
                                   const FeatureBoardSpec* expected = nullptr);
  static Result<FeatureBoard> createAnonymous(const FeatureBoardSpec& spec);

  FeatureBoard(FeatureBoard&&) noexcept = default;
  FeatureBoard& operator=(FeatureBoard&&) noexcept = default;
  FeatureBoard(const FeatureBoard&) = delete;
  FeatureBoard& operator=(const FeatureBoard&) = delete;

  // Writer (one at a time). meta.tokens = S in 1..S_max, meta.dim = D, tokens.size() = S*D
  // (row-major), is_image/valid.size() = S with 0/1 bytes, at least one valid token, every
  // token finite, n_cameras <= 8, feature_seq 0 (= latestSeq() + 1) or > latestSeq();
  // otherwise kBadArgument / kNonFinite and nothing is written. RT-safe.
  BoardStatus write(const FeatureMeta& meta, std::span<const float> tokens,
                    std::span<const uint8_t> is_image, std::span<const uint8_t> valid) noexcept;

  // Reader. Spans must hold S_max*D / S_max / S_max entries (kBadArgument otherwise); rows
  // [0, meta.tokens) are written. Returns kOk, kEmpty, kBusy, kCorrupt (tokens > S_max or 0,
  // dim != D, mask byte not 0/1, no valid token, n_cameras > 8, bad seq) or kNonFinite.
  BoardStatus read(FeatureMeta& meta, std::span<float> tokens, std::span<uint8_t> is_image,
                   std::span<uint8_t> valid) const noexcept;
  // Sequence number of the latest write (0 = none): one acquire load. RT-safe.
  uint64_t latestSeq() const noexcept;

  uint32_t maxTokens() const { return max_tokens_; }
  uint32_t dim() const { return dim_; }
  const std::string& name() const { return map_.name(); }
  size_t bytes() const { return map_.size(); }
  bool writable() const { return map_.writable(); }
  char* rawBase() const { return map_.base(); }  // tests write malformed contents through it

 private:
  FeatureBoard(BoardMapping m, uint32_t s, uint32_t d, const FeatLayout& lay)
      : map_(std::move(m)), max_tokens_(s), dim_(d), lay_(lay) {}
  static Result<FeatureBoard> initialise(BoardMapping m, const FeatureBoardSpec& spec);
  FeatHeader* header() const { return reinterpret_cast<FeatHeader*>(map_.base()); }  // NOLINT
  FeatBufferHeader* buffer(uint64_t b) const;
  std::atomic<uint64_t>* words(FeatBufferHeader* buf, uint64_t offset) const;

  BoardMapping map_;
  uint32_t max_tokens_ = 0;
  uint32_t dim_ = 0;
  FeatLayout lay_{};  // geometry validated at setup; never re-read from shm
};

Result<void> checkFeatureSpec(const FeatureBoardSpec& spec);

}  // namespace drift::vision
