#pragma once
// Pieces shared by the observation board and the feature board (issue 8): the status enum,
// the common 64-byte header prefix, the mapping of a named or anonymous shm segment, and the
// word-wise seqlock copies.
//
// Both boards are seqlocked latest-value slots whose payload lives in shared memory as
// naturally aligned 8-byte words. The writer stores every payload word with release, the
// reader acquire-loads every word (the fence-free seqlock of comms/dds/latest_board.hpp): a
// reader that sees any word of a newer write also sees the odd generation stored before it,
// so its re-check fails. Concurrent access is therefore never a data race in the C++ memory
// model (ThreadSanitizer agrees), and on x86-64 the loads and stores are plain moves.
// Layout byte by byte: docs/vision_boards.md.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "config/result.hpp"

namespace drift::policy {

enum class BoardStatus : uint32_t {
  kOk = 0,
  kEmpty = 1,        // nothing was ever committed
  kBusy = 2,         // every bounded attempt raced with the writer (try again later)
  kCorrupt = 3,      // sizes/counts/masks in shm inconsistent with the header (broken writer)
  kNonFinite = 4,    // a NaN/Inf token (feature board)
  kBadArgument = 5,  // the caller's own arguments are wrong (index, span size, sequence)
};
const char* toString(BoardStatus s);

inline constexpr uint64_t kObservationMagic = 0x3153424F54465244ULL;   // "DRFTOBS1" little-endian
inline constexpr uint64_t kFeatureMagic = 0x3141454654465244ULL;       // "DRFTFEA1" little-endian
inline constexpr uint64_t kQueueSegmentMagic = 0x3154524654464944ULL;  // rt::kSegmentMagic
inline constexpr size_t kBoardCacheLine = 64;
inline constexpr uint32_t kBoardLayoutVersion = 1;
inline constexpr uint32_t kReadAttempts = 16;  // bounded seqlock retries per read

// The first 64 bytes of either board. Geometry follows in the board's own header.
struct BoardPrefix {
  uint64_t magic;         // 0: kObservationMagic or kFeatureMagic
  uint32_t version;       // 8: kBoardLayoutVersion
  uint32_t header_bytes;  // 12: sizeof the board's header
  uint32_t owner_pid;     // 16: process that created the board (the daemon)
  // ready: release-stored (= 1) by the creator after every geometry field is written;
  // acquire-loaded by open() before it reads them.
  std::atomic<uint32_t> ready;  // 20
  int64_t created_ns;           // 24: CLOCK_REALTIME at creation (diagnostics)
  uint64_t layout_hash;         // 32: FNV-1a over the geometry and offsets
  uint64_t total_bytes;         // 40: size of the mapping the layout needs
  uint64_t reserved[2];         // 48
};
static_assert(sizeof(BoardPrefix) == 64);
static_assert(offsetof(BoardPrefix, owner_pid) == 16);
static_assert(offsetof(BoardPrefix, ready) == 20);
static_assert(offsetof(BoardPrefix, total_bytes) == 40);
static_assert(std::atomic<uint64_t>::is_always_lock_free);
static_assert(std::atomic<uint32_t>::is_always_lock_free);
static_assert(std::atomic<int64_t>::is_always_lock_free);
static_assert(std::atomic<double>::is_always_lock_free);
static_assert(sizeof(std::atomic<uint64_t>) == 8 && sizeof(std::atomic<double>) == 8);

// How open() maps a board: readers map it read-only (they cannot corrupt it).
enum class BoardAccess : uint32_t { kRead = 0, kWrite = 1 };

struct BoardCreateOptions {
  uint32_t mode = 0600;  // permission bits; world access is refused
  std::string group;     // optional group that owns the segment
};

// One mapping of a board segment. Non-RT; the accessors are pointer arithmetic.
class BoardMapping {
 public:
  // Creates `name` (O_EXCL) with `bytes`, zero-filled. A segment of that name owned by a live
  // process (other than this one) is refused; one left by a dead owner, or not a drift
  // segment, is replaced. `what` names the board in messages ("observation board").
  static Result<BoardMapping> create(const std::string& name, size_t bytes,
                                     const BoardCreateOptions& opts, const char* what);
  // Maps an existing segment; the caller validates the header (validatePrefix + its own).
  static Result<BoardMapping> open(const std::string& name, bool writable, const char* what);
  // MAP_SHARED | MAP_ANONYMOUS: private to the process, shared across fork().
  static Result<BoardMapping> anonymous(size_t bytes, const char* what);

  BoardMapping() = default;
  BoardMapping(BoardMapping&& o) noexcept;
  BoardMapping& operator=(BoardMapping&& o) noexcept;
  BoardMapping(const BoardMapping&) = delete;
  BoardMapping& operator=(const BoardMapping&) = delete;
  ~BoardMapping();

  char* base() const { return static_cast<char*>(base_); }
  size_t size() const { return size_; }
  const std::string& name() const { return name_; }
  bool owner() const { return owner_; }
  bool writable() const { return writable_; }

 private:
  BoardMapping(void* b, size_t s, std::string n, bool owner, bool writable)
      : base_(b), size_(s), name_(std::move(n)), owner_(owner), writable_(writable) {}
  void release() noexcept;

  void* base_ = nullptr;
  size_t size_ = 0;
  std::string name_;
  bool owner_ = false;  // unlinks the name on destruction
  bool writable_ = false;
};

// Fills the prefix (ready stays 0; the board releases it once its own header is written).
void initPrefix(BoardPrefix& p, uint64_t magic, uint32_t header_bytes, uint64_t hash,
                uint64_t total_bytes);
// Checks magic, version, header size, ready and the mapped size against the layout the
// opener computed. `where` starts every message ("observation board '/x': ").
Result<void> validatePrefix(const BoardPrefix& p, size_t mapped, uint64_t magic,
                            uint32_t header_bytes, const std::string& where);

uint64_t boardAlignUp(uint64_t v, uint64_t a);
uint64_t boardFnv1a(uint64_t h, uint64_t v);
inline constexpr uint64_t kFnvBasis = 0xcbf29ce484222325ULL;
int64_t monotonicNs() noexcept;

// --- word-wise seqlock payload copies (regions are 8-byte aligned and padded to 8 bytes) ---

// Writer side. RT-safe.
inline void storeWords(std::atomic<uint64_t>* dst, const void* src, size_t bytes) noexcept {
  const auto* s = static_cast<const unsigned char*>(src);
  const size_t full = bytes / 8;
  for (size_t i = 0; i < full; ++i) {
    uint64_t w;
    std::memcpy(&w, s + 8 * i, 8);
    // release: a reader whose acquire load sees this word also sees the odd generation.
    dst[i].store(w, std::memory_order_release);
  }
  if (const size_t tail = bytes % 8; tail != 0) {
    uint64_t w = 0;
    std::memcpy(&w, s + 8 * full, tail);
    // release: as above (the padding bytes of the last word are zero).
    dst[full].store(w, std::memory_order_release);
  }
}

// Reader side. RT-safe.
inline void loadWords(void* dst, const std::atomic<uint64_t>* src, size_t bytes) noexcept {
  auto* d = static_cast<unsigned char*>(dst);
  const size_t full = bytes / 8;
  for (size_t i = 0; i < full; ++i) {
    // acquire: pairs with the writer's release store of the word (see storeWords).
    const uint64_t w = src[i].load(std::memory_order_acquire);
    std::memcpy(d + 8 * i, &w, 8);
  }
  if (const size_t tail = bytes % 8; tail != 0) {
    // acquire: as above.
    const uint64_t w = src[full].load(std::memory_order_acquire);
    std::memcpy(d + 8 * full, &w, tail);
  }
}

// Generation the writer stores before filling a buffer: the next odd value (a writer killed
// mid-write leaves an odd value; the next one skips past it).
inline uint64_t nextOdd(uint64_t g) noexcept {
  return (g & 1U) != 0 ? g + 2 : g + 1;
}

}  // namespace drift::policy
