#pragma once
// ShmSegment: owns one mapping of the driftd shared-memory segment.
//
// The daemon create()s it, writers and observers open() it and get a clear error if its layout
// differs from theirs. The mapping itself is a base::ShmMapping.
//
// A name that is already taken (create(), docs/operations.md "The shm name"):
//  * not a drift-rt chunk-queue segment of this layout version (too small, wrong magic, wrong
//    version or header size, a size that disagrees with its own header) -> refused with a
//    message naming the file and what to do; it is never deleted;
//  * a segment created by this process -> replaced;
//  * a segment whose owner_pid is alive and is a driftd (/proc/<pid>/comm is "driftd", or it
//    runs the same executable as this process) -> refused ("belongs to a running driftd");
//  * otherwise its driftd is gone (owner dead, or the pid now belongs to another program after
//    pid reuse) -> stale: unlinked and created afresh, whatever geometry it had. Non-RT: every
//    function here may allocate and do syscalls; the
// accessors are plain pointer arithmetic and may be used from any thread.

#include <string>

#include "base/result.hpp"
#include "base/shm_mapping.hpp"
#include "rt/shm_layout.hpp"

namespace drift::rt {

using CreateOptions = base::ShmCreateOptions;

// The process name (/proc/<pid>/comm) of the daemon that owns chunk-queue segments.
inline constexpr const char* kDaemonProcessName = "driftd";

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

  ShmSegment(ShmSegment&& o) noexcept = default;
  ShmSegment& operator=(ShmSegment&& o) noexcept = default;
  ShmSegment(const ShmSegment&) = delete;
  ShmSegment& operator=(const ShmSegment&) = delete;
  ~ShmSegment() = default;

  SegmentHeader* header() const { return reinterpret_cast<SegmentHeader*>(map_.base()); }  // NOLINT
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
  const std::string& name() const { return map_.name(); }
  size_t size() const { return map_.size(); }
  bool owner() const { return map_.owner(); }

 private:
  explicit ShmSegment(base::ShmMapping map) : map_(std::move(map)) {}
  uint64_t slotBase(uint32_t i) const {
    return header()->slots_offset + static_cast<uint64_t>(i) * header()->slot_stride;
  }
  template <typename T>
  T* at(uint64_t off) const {
    return reinterpret_cast<T*>(map_.base() + off);  // NOLINT
  }

  base::ShmMapping map_;  // owns the name (unlinks it) when created by create()
};

// Checks the header of a mapped segment against the layout this build computes.
Result<void> validateHeader(const SegmentHeader& h, size_t mapped_bytes, const std::string& name);

// create()'s rule for a name that is already taken (see the top of this file): ok = stale,
// replace it; an error = refuse, with the message to show.
Result<void> checkExistingSegment(const std::string& name);

}  // namespace drift::rt
