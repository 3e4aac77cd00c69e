#pragma once
// ShmMapping: RAII ownership of one mapping of a POSIX shared-memory object (shm_open + mmap),
// the one place where drift-rt creates, opens, maps and unlinks shm names. rt::ShmSegment (the
// chunk queue) and the observation/feature boards are layouts on top of it; what a name that
// already exists means (replace it, refuse it) is theirs to decide (`on_existing`).
//
// Non-RT: every function may allocate and make system calls. The accessors are plain reads.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "base/result.hpp"

namespace drift::base {

struct ShmCreateOptions {
  uint32_t mode = 0600;  // permission bits (<= 0777); world access is refused
  std::string group;     // optional group name that owns the object
};

// How an existing object is mapped: readers map read-only (they cannot corrupt it).
enum class ShmAccess : uint8_t { kRead = 0, kWrite = 1 };

// Decides what create() does with a name that is already taken: return ok to have it unlinked
// and created afresh, an error (naming the object and what to do) to refuse.
using ShmExistingPolicy = std::function<Result<void>(const std::string& name)>;

class ShmMapping {
 public:
  // Creates `name` (O_CREAT | O_EXCL) with `bytes` zero-filled bytes, exactly `opts.mode`
  // (the umask neither widens nor narrows it) and group `opts.group`, mapped read-write; the
  // mapping owns the name (unlinks it on destruction). If the name exists, `on_existing`
  // decides (no policy: refused). `what` starts every message ("shm segment '/x': ...").
  static Result<ShmMapping> create(const std::string& name, size_t bytes,
                                   const ShmCreateOptions& opts, const std::string& what,
                                   const ShmExistingPolicy& on_existing = {});
  // Maps the whole of an existing object; refused when it is smaller than `min_bytes`.
  static Result<ShmMapping> open(const std::string& name, ShmAccess access, const std::string& what,
                                 size_t min_bytes = 0);
  // MAP_SHARED | MAP_ANONYMOUS, zero-filled: private to the process, shared across fork().
  static Result<ShmMapping> anonymous(size_t bytes, const std::string& what);

  // Checks create()'s options without touching any name ("mode must not give world access").
  static Result<void> checkOptions(const ShmCreateOptions& opts, const std::string& what);

  ShmMapping() = default;
  ShmMapping(ShmMapping&& o) noexcept;
  ShmMapping& operator=(ShmMapping&& o) noexcept;
  ShmMapping(const ShmMapping&) = delete;
  ShmMapping& operator=(const ShmMapping&) = delete;
  ~ShmMapping();

  char* base() const { return static_cast<char*>(base_); }
  size_t size() const { return size_; }
  const std::string& name() const { return name_; }  // "<anonymous>" for anonymous mappings
  bool owner() const { return owner_; }              // unlinks the name on destruction
  bool writable() const { return writable_; }
  bool mapped() const { return base_ != nullptr; }

 private:
  ShmMapping(void* b, size_t s, std::string n, bool owner, bool writable)
      : base_(b), size_(s), name_(std::move(n)), owner_(owner), writable_(writable) {}
  void release() noexcept;

  void* base_ = nullptr;
  size_t size_ = 0;
  std::string name_;
  bool owner_ = false;
  bool writable_ = false;
};

}  // namespace drift::base
