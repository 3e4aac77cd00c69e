#pragma once
// ShmSegment: owns one mapping of the driftd shared-memory segment.
//
// The daemon create()s it (O_EXCL; a segment left by a dead driftd is replaced, one owned by a
// live driftd is refused), writers and observers open() it and get a clear error if its
// layout differs from theirs. Non-RT: every function here may allocate and do syscalls; the
// accessors are plain pointer arithmetic and may be used from any thread.

#include <string>

#include "config/result.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

struct CreateOptions {
  uint32_t mode = 0600;  // permission bits; world access is refused
  std::string group;     // optional group name that owns the segment
};

class ShmSegment {
 public:
  static Result<ShmSegment> create(const std::string& name, const SegmentSpec& spec,
                                   const CreateOptions& opts = {});
  // Opens an existing segment. `expected` (optional) must match its geometry exactly.
  static Result<ShmSegment> open(const std::string& name, bool writable,
                                 const SegmentSpec* expected = nullptr);
  // Anonymous (process-private or fork-shared) segment with the same layout, for tests and
  // in-process use. Shared across fork() because it is MAP_SHARED.
  static Result<ShmSegment> createAnonymous(const SegmentSpec& spec);

  ShmSegment(ShmSegment&& o) noexcept;
  ShmSegment& operator=(ShmSegment&& o) noexcept;
  ShmSegment(const ShmSegment&) = delete;
  ShmSegment& operator=(const ShmSegment&) = delete;
  ~ShmSegment();

  SegmentHeader* header() const { return static_cast<SegmentHeader*>(base_); }
  StateBlock* state() const { return at<StateBlock>(header()->state_offset); }
  TelemetryBlock* telemetry() const { return at<TelemetryBlock>(header()->telemetry_offset); }
  SlotHeader* slot(uint32_t i) const { return at<SlotHeader>(slotBase(i)); }
  float* slotRows(uint32_t i) const { return at<float>(slotBase(i) + header()->slot_rows_offset); }
  uint8_t* slotMask(uint32_t i) const {
    return at<uint8_t>(slotBase(i) + header()->slot_mask_offset);
  }
  uint32_t horizon() const { return header()->horizon; }
  uint32_t dims() const { return header()->dims; }
  uint32_t capacity() const { return header()->capacity; }
  const std::string& name() const { return name_; }
  size_t size() const { return size_; }
  bool owner() const { return owner_; }

 private:
  ShmSegment(void* base, size_t size, std::string name, bool owner)
      : base_(base), size_(size), name_(std::move(name)), owner_(owner) {}
  uint64_t slotBase(uint32_t i) const {
    return header()->slots_offset + static_cast<uint64_t>(i) * header()->slot_stride;
  }
  template <typename T>
  T* at(uint64_t off) const {
    return reinterpret_cast<T*>(static_cast<char*>(base_) + off);  // NOLINT
  }
  void release() noexcept;

  void* base_ = nullptr;
  size_t size_ = 0;
  std::string name_;
  bool owner_ = false;  // unlinks the name on destruction
};

// Checks the header of a mapped segment against the layout this build computes.
Result<void> validateHeader(const SegmentHeader& h, size_t mapped_bytes, const std::string& name);

}  // namespace drift::rt
