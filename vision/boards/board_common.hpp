#pragma once
// Pieces shared by the observation board and the feature board (issue 8): the status enum,
// the common 64-byte header prefix and the mapping of a named or anonymous shm segment (a
// base::ShmMapping with the boards' rule for a name that is already taken).
//
// Both boards are seqlocked latest-value slots whose payload lives in shared memory as
// naturally aligned 8-byte words, copied with the word seqlock of base/seqlock.hpp (release
// word stores, acquire word loads: never a data race, no fences).
// Layout byte by byte: docs/vision_boards.md.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>

#include "base/cache_line.hpp"
#include "base/clock.hpp"
#include "base/hash.hpp"
#include "base/result.hpp"
#include "base/seqlock.hpp"
#include "base/shm_mapping.hpp"

namespace drift::vision {

using base::kFnvBasis;
using base::loadWords;
using base::monotonicNs;
using base::nextOdd;
using base::storeWords;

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
inline constexpr size_t kBoardCacheLine = base::kCacheLine;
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

using BoardCreateOptions = base::ShmCreateOptions;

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

  char* base() const { return map_.base(); }
  size_t size() const { return map_.size(); }
  const std::string& name() const { return map_.name(); }
  bool owner() const { return map_.owner(); }  // unlinks the name on destruction
  bool writable() const { return map_.writable(); }

 private:
  explicit BoardMapping(base::ShmMapping m) : map_(std::move(m)) {}

  base::ShmMapping map_;
};

// Fills the prefix (ready stays 0; the board releases it once its own header is written).
void initPrefix(BoardPrefix& p, uint64_t magic, uint32_t header_bytes, uint64_t hash,
                uint64_t total_bytes);
// Checks magic, version, header size, ready and the mapped size against the layout the
// opener computed. `where` starts every message ("observation board '/x': ").
Result<void> validatePrefix(const BoardPrefix& p, size_t mapped, uint64_t magic,
                            uint32_t header_bytes, const std::string& where);

}  // namespace drift::vision
