#include "vision/boards/board_common.hpp"

#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>

namespace drift::policy {

namespace {

bool processAlive(uint32_t pid) {
  if (pid == 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// Reads the owner of an existing segment named `name`: 0 if it is not a board (or cannot be
// read); sets `foreign_drift` when it is another drift segment (the chunk queue) that must not
// be replaced by a board.
uint32_t existingOwner(const std::string& name, bool& foreign_drift) {
  foreign_drift = false;
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd < 0) return 0;
  struct stat st {};
  uint32_t owner = 0;
  if (::fstat(fd, &st) == 0 && st.st_size >= static_cast<off_t>(sizeof(BoardPrefix))) {
    void* p = ::mmap(nullptr, sizeof(BoardPrefix), PROT_READ, MAP_SHARED, fd, 0);
    if (p != MAP_FAILED) {
      BoardPrefix pre;
      std::memcpy(static_cast<void*>(&pre), p, sizeof(pre));
      if (pre.magic == kObservationMagic || pre.magic == kFeatureMagic) owner = pre.owner_pid;
      if (pre.magic == kQueueSegmentMagic) foreign_drift = true;
      ::munmap(p, sizeof(BoardPrefix));
    }
  }
  ::close(fd);
  return owner;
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

uint64_t boardAlignUp(uint64_t v, uint64_t a) {
  return (v + a - 1) / a * a;
}

uint64_t boardFnv1a(uint64_t h, uint64_t v) {
  for (int i = 0; i < 8; ++i) {
    h ^= (v >> (8 * i)) & 0xFFU;
    h *= 0x100000001b3ULL;
  }
  return h;
}

int64_t monotonicNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void initPrefix(BoardPrefix& p, uint64_t magic, uint32_t header_bytes, uint64_t hash,
                uint64_t total_bytes) {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  p.magic = magic;
  p.version = kBoardLayoutVersion;
  p.header_bytes = header_bytes;
  p.owner_pid = static_cast<uint32_t>(::getpid());
  p.created_ns = static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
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
  if ((opts.mode & 0007U) != 0) return makeError(where + "mode must not give world access");
  if ((opts.mode & ~0777U) != 0) return makeError(where + "mode has bits outside 0777");
  int fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, opts.mode);
  if (fd < 0 && errno == EEXIST) {
    // Same rule as rt/shm_segment.cpp: refuse a live owner, replace a dead one.
    bool foreign = false;
    const uint32_t owner = existingOwner(name, foreign);
    if (foreign) return makeError(where + "the name is taken by a driftd chunk-queue segment");
    if (processAlive(owner) && owner != static_cast<uint32_t>(::getpid())) {
      return makeError(where + "belongs to a running process (pid " + std::to_string(owner) + ")");
    }
    ::shm_unlink(name.c_str());
    fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, opts.mode);
  }
  if (fd < 0) return errnoError(where + "shm_open");
  auto fail = [&](Error e) -> Result<BoardMapping> {
    ::close(fd);
    ::shm_unlink(name.c_str());
    return e;
  };
  // The umask must not widen or narrow what the config asked for.
  if (::fchmod(fd, opts.mode) != 0) return fail(errnoError(where + "fchmod"));
  if (!opts.group.empty()) {
    const group* g = ::getgrnam(opts.group.c_str());
    if (g == nullptr) return fail(makeError(where + "group '" + opts.group + "' does not exist"));
    if (::fchown(fd, static_cast<uid_t>(-1), g->gr_gid) != 0) {
      return fail(errnoError(where + "fchown to group " + opts.group));
    }
  }
  if (::ftruncate(fd, static_cast<off_t>(bytes)) != 0) return fail(errnoError(where + "ftruncate"));
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (p == MAP_FAILED) return fail(errnoError(where + "mmap"));
  ::close(fd);
  return BoardMapping(p, bytes, name, true, true);
}

Result<BoardMapping> BoardMapping::open(const std::string& name, bool writable, const char* what) {
  const std::string where = std::string(what) + " '" + name + "': ";
  const int fd = ::shm_open(name.c_str(), writable ? O_RDWR : O_RDONLY, 0);
  if (fd < 0) return errnoError(where + "shm_open");
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    auto e = errnoError(where + "fstat");
    ::close(fd);
    return e;
  }
  const auto bytes = static_cast<size_t>(st.st_size);
  if (bytes < sizeof(BoardPrefix)) {
    ::close(fd);
    return makeError(where + "segment is " + std::to_string(bytes) +
                     " bytes, too small for a board header (truncated)");
  }
  // Readers map read-only: they cannot corrupt the writer's board.
  void* p =
      ::mmap(nullptr, bytes, writable ? PROT_READ | PROT_WRITE : PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) return errnoError(where + "mmap");
  return BoardMapping(p, bytes, name, false, writable);
}

Result<BoardMapping> BoardMapping::anonymous(size_t bytes, const char* what) {
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) return errnoError(std::string("mmap(anonymous ") + what + ")");
  return BoardMapping(p, bytes, "<anonymous>", false, true);
}

BoardMapping::BoardMapping(BoardMapping&& o) noexcept
    : base_(o.base_),
      size_(o.size_),
      name_(std::move(o.name_)),
      owner_(o.owner_),
      writable_(o.writable_) {
  o.base_ = nullptr;
  o.owner_ = false;
}

BoardMapping& BoardMapping::operator=(BoardMapping&& o) noexcept {
  if (this != &o) {
    release();
    base_ = o.base_;
    size_ = o.size_;
    name_ = std::move(o.name_);
    owner_ = o.owner_;
    writable_ = o.writable_;
    o.base_ = nullptr;
    o.owner_ = false;
  }
  return *this;
}

BoardMapping::~BoardMapping() {
  release();
}

void BoardMapping::release() noexcept {
  if (base_ != nullptr) {
    ::munmap(base_, size_);
    base_ = nullptr;
  }
  if (owner_) {
    ::shm_unlink(name_.c_str());
    owner_ = false;
  }
}

}  // namespace drift::policy
