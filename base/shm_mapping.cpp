#include "base/shm_mapping.hpp"

#include <fcntl.h>
#include <grp.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace drift::base {

namespace {

std::string prefix(const std::string& what, const std::string& name) {
  return what + " '" + name + "': ";
}

}  // namespace

Result<void> ShmMapping::checkOptions(const ShmCreateOptions& opts, const std::string& what) {
  if ((opts.mode & 0007U) != 0) return makeError(what + ": mode must not give world access");
  if ((opts.mode & ~0777U) != 0) return makeError(what + ": mode has bits outside 0777");
  return {};
}

Result<ShmMapping> ShmMapping::create(const std::string& name, size_t bytes,
                                      const ShmCreateOptions& opts, const std::string& what,
                                      const ShmExistingPolicy& on_existing) {
  const std::string where = prefix(what, name);
  if (auto r = checkOptions(opts, what + " '" + name + "'"); !r) return makeError(r.error());
  if (bytes == 0) return makeError(where + "size 0 requested");
  int fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, opts.mode);
  if (fd < 0 && errno == EEXIST) {
    if (!on_existing) return makeError(where + "the name is already taken");
    if (auto r = on_existing(name); !r) return makeError(r.error());
    ::shm_unlink(name.c_str());
    fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, opts.mode);
  }
  if (fd < 0) return errnoError(where + "shm_open");
  auto fail = [&](Error e) -> Result<ShmMapping> {
    ::close(fd);
    ::shm_unlink(name.c_str());
    return e;
  };
  // The umask must not widen or narrow what the caller asked for.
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
  return ShmMapping(p, bytes, name, true, true);
}

Result<ShmMapping> ShmMapping::open(const std::string& name, ShmAccess access,
                                    const std::string& what, size_t min_bytes) {
  const std::string where = prefix(what, name);
  const bool writable = access == ShmAccess::kWrite;
  const int fd = ::shm_open(name.c_str(), writable ? O_RDWR : O_RDONLY, 0);
  if (fd < 0) return errnoError(where + "shm_open");
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    auto e = errnoError(where + "fstat");
    ::close(fd);
    return e;
  }
  const auto bytes = static_cast<size_t>(st.st_size);
  if (bytes == 0 || bytes < min_bytes) {
    ::close(fd);
    return makeError(where + "is " + std::to_string(bytes) + " bytes, too small for its " +
                     std::to_string(min_bytes) +
                     "-byte header (truncated or not a drift-rt object)");
  }
  void* p =
      ::mmap(nullptr, bytes, writable ? PROT_READ | PROT_WRITE : PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) return errnoError(where + "mmap");
  return ShmMapping(p, bytes, name, false, writable);
}

Result<ShmMapping> ShmMapping::anonymous(size_t bytes, const std::string& what) {
  if (bytes == 0) return makeError("mmap(anonymous " + what + "): size 0 requested");
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) return errnoError("mmap(anonymous " + what + ")");
  return ShmMapping(p, bytes, "<anonymous>", false, true);
}

ShmMapping::ShmMapping(ShmMapping&& o) noexcept
    : base_(std::exchange(o.base_, nullptr)),
      size_(std::exchange(o.size_, 0)),
      name_(std::move(o.name_)),
      owner_(std::exchange(o.owner_, false)),
      writable_(std::exchange(o.writable_, false)) {}

ShmMapping& ShmMapping::operator=(ShmMapping&& o) noexcept {
  if (this != &o) {
    release();
    base_ = std::exchange(o.base_, nullptr);
    size_ = std::exchange(o.size_, 0);
    name_ = std::move(o.name_);
    owner_ = std::exchange(o.owner_, false);
    writable_ = std::exchange(o.writable_, false);
  }
  return *this;
}

ShmMapping::~ShmMapping() {
  release();
}

void ShmMapping::release() noexcept {
  if (base_ != nullptr) {
    ::munmap(base_, size_);
    base_ = nullptr;
  }
  if (owner_) {
    ::shm_unlink(name_.c_str());
    owner_ = false;
  }
}

}  // namespace drift::base
