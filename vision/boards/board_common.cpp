#include "vision/boards/board_common.hpp"

#include <unistd.h>

#include <cstring>

#include "base/process.hpp"

namespace drift::vision {

namespace {

// Reads the owner of an existing segment named `name`: 0 if it is not a board (or cannot be
// read); sets `foreign_drift` when it is another drift segment (the chunk queue) that must not
// be replaced by a board.
uint32_t existingOwner(const std::string& name, bool& foreign_drift) {
  foreign_drift = false;
  auto m = base::ShmMapping::open(name, base::ShmAccess::kRead, "board", sizeof(BoardPrefix));
  if (!m) return 0;
  BoardPrefix pre;
  std::memcpy(static_cast<void*>(&pre), m->base(), sizeof(pre));
  if (pre.magic == kQueueSegmentMagic) foreign_drift = true;
  return pre.magic == kObservationMagic || pre.magic == kFeatureMagic ? pre.owner_pid : 0;
}

}  // namespace

const char* toString(BoardStatus s) {
  switch (s) {
    case BoardStatus::kOk:
      return "ok";
    case BoardStatus::kEmpty:
      return "empty";
    case BoardStatus::kBusy:
      return "busy";
    case BoardStatus::kCorrupt:
      return "corrupt";
    case BoardStatus::kNonFinite:
      return "non_finite";
    case BoardStatus::kBadArgument:
      return "bad_argument";
  }
  return "unknown";
}

void initPrefix(BoardPrefix& p, uint64_t magic, uint32_t header_bytes, uint64_t hash,
                uint64_t total_bytes) {
  p.magic = magic;
  p.version = kBoardLayoutVersion;
  p.header_bytes = header_bytes;
  p.owner_pid = static_cast<uint32_t>(::getpid());
  p.created_ns = base::realtimeNs();
  p.layout_hash = hash;
  p.total_bytes = total_bytes;
}

Result<void> validatePrefix(const BoardPrefix& p, size_t mapped, uint64_t magic,
                            uint32_t header_bytes, const std::string& where) {
  if (p.magic != magic) {
    if (p.magic == kObservationMagic) return makeError(where + "is an observation board");
    if (p.magic == kFeatureMagic) return makeError(where + "is a feature board");
    if (p.magic == kQueueSegmentMagic) return makeError(where + "is a driftd chunk-queue segment");
    return makeError(where + "bad magic (not a drift board)");
  }
  if (p.version != kBoardLayoutVersion) {
    return makeError(where + "layout version " + std::to_string(p.version) +
                     ", this build speaks version " + std::to_string(kBoardLayoutVersion));
  }
  if (p.header_bytes != header_bytes) {
    return makeError(where + "header is " + std::to_string(p.header_bytes) +
                     " bytes, this build's is " + std::to_string(header_bytes));
  }
  // acquire: pairs with the creator's release of `ready` (geometry written before it).
  if (p.ready.load(std::memory_order_acquire) != 1) {
    return makeError(where + "not initialised yet (ready != 1)");
  }
  if (p.total_bytes > mapped) {
    return makeError(where + "segment is " + std::to_string(mapped) + " bytes, its header says " +
                     std::to_string(p.total_bytes) + " (truncated)");
  }
  return {};
}

Result<BoardMapping> BoardMapping::create(const std::string& name, size_t bytes,
                                          const BoardCreateOptions& opts, const char* what) {
  const std::string where = std::string(what) + " '" + name + "': ";
  // Same owner rule as the chunk queue's first version: refuse a live owner, replace a dead
  // one or a file that is not a drift board; never replace the chunk-queue segment.
  auto on_existing = [&where](const std::string& n) -> Result<void> {
    bool foreign = false;
    const uint32_t owner = existingOwner(n, foreign);
    if (foreign) return makeError(where + "the name is taken by a driftd chunk-queue segment");
    if (base::processAlive(owner) && owner != static_cast<uint32_t>(::getpid())) {
      return makeError(where + "belongs to a running process (pid " + std::to_string(owner) + ")");
    }
    return {};
  };
  auto m = base::ShmMapping::create(name, bytes, opts, what, on_existing);
  if (!m) return makeError(m.error());
  return BoardMapping(std::move(m.value()));
}

Result<BoardMapping> BoardMapping::open(const std::string& name, bool writable, const char* what) {
  // Readers map read-only: they cannot corrupt the writer's board.
  auto m = base::ShmMapping::open(name, writable ? base::ShmAccess::kWrite : base::ShmAccess::kRead,
                                  what, sizeof(BoardPrefix));
  if (!m) return makeError(m.error());
  return BoardMapping(std::move(m.value()));
}

Result<BoardMapping> BoardMapping::anonymous(size_t bytes, const char* what) {
  auto m = base::ShmMapping::anonymous(bytes, what);
  if (!m) return makeError(m.error());
  return BoardMapping(std::move(m.value()));
}

}  // namespace drift::vision
