#include "rt/shm_segment.hpp"

#include <unistd.h>

#include <cstdio>
#include <new>
#include <utility>

#include "base/hash.hpp"
#include "base/process.hpp"
#include "config/config.hpp"

namespace drift::rt {

namespace {

using base::alignUp;
using base::fnv1a;

void initialise(void* base, const SegmentSpec& spec, const SegmentLayout& lay) {
  auto* h = new (base) SegmentHeader{};
  h->magic = kSegmentMagic;
  h->layout_version = kLayoutVersion;
  h->header_bytes = sizeof(SegmentHeader);
  h->horizon = spec.horizon;
  h->dims = spec.dims;
  h->capacity = spec.capacity;
  h->joints = spec.joints;
  h->layout_hash = lay.hash;
  h->total_bytes = lay.total_bytes;
  h->state_offset = lay.state_offset;
  h->telemetry_offset = lay.telemetry_offset;
  h->slots_offset = lay.slots_offset;
  h->slot_stride = lay.slot_stride;
  h->slot_rows_offset = lay.slot_rows_offset;
  h->slot_mask_offset = lay.slot_mask_offset;
  h->action_hz = spec.action_hz;
  h->ticks_per_step = spec.ticks_per_step;
  h->owner_pid = static_cast<uint32_t>(::getpid());
  h->epoch.store(1, std::memory_order_relaxed);
  h->hazard[0].store(kNoSlot, std::memory_order_relaxed);
  h->hazard[1].store(kNoSlot, std::memory_order_relaxed);
  char* b = static_cast<char*>(base);
  new (b + lay.state_offset) StateBlock{};
  auto* t = new (b + lay.telemetry_offset) TelemetryBlock{};
  t->last_delay.store(-1, std::memory_order_relaxed);
  t->governor.last_excess_delay.store(-1, std::memory_order_relaxed);
  t->governor.last_excess_step.store(-1, std::memory_order_relaxed);
  t->hal.capacity = kHalCounterSlots;
  for (uint32_t i = 0; i < spec.capacity; ++i) {
    new (b + lay.slots_offset + i * lay.slot_stride) SlotHeader{};
  }
  // Publishes the geometry above to openers (they acquire-load `ready`).
  h->ready.store(1, std::memory_order_release);
}

Result<void> checkSpec(const SegmentSpec& s) {
  if (s.horizon < 1 || s.horizon > 4096) return makeError("segment horizon out of range");
  if (s.dims < 1 || s.dims > 4096) return makeError("segment dims out of range");
  if (s.capacity < 4 || s.capacity > 64) return makeError("segment capacity must be in [4, 64]");
  if (s.joints > kMaxJoints) return makeError("segment joints out of range");
  return {};
}

}  // namespace

SegmentLayout computeLayout(const SegmentSpec& spec) {
  SegmentLayout l{};
  l.state_offset = alignUp(sizeof(SegmentHeader), kCacheLine);
  l.telemetry_offset = alignUp(l.state_offset + sizeof(StateBlock), kCacheLine);
  l.slots_offset = alignUp(l.telemetry_offset + sizeof(TelemetryBlock), 4096);
  l.slot_rows_offset = sizeof(SlotHeader);
  const uint64_t rows_bytes = uint64_t{spec.horizon} * spec.dims * sizeof(float);
  l.slot_mask_offset = l.slot_rows_offset + rows_bytes;
  l.slot_stride = alignUp(l.slot_mask_offset + spec.dims, kCacheLine);
  l.total_bytes = alignUp(l.slots_offset + l.slot_stride * spec.capacity, 4096);
  uint64_t h = base::kFnvBasis;
  for (uint64_t v :
       {uint64_t{kLayoutVersion}, uint64_t{spec.horizon}, uint64_t{spec.dims},
        uint64_t{spec.capacity}, uint64_t{spec.joints}, uint64_t{kMaxJoints},
        uint64_t{kLatencyBins}, uint64_t{kAdoptionLog}, uint64_t{sizeof(SegmentHeader)},
        uint64_t{sizeof(SlotHeader)}, uint64_t{sizeof(StateBlock)},
        uint64_t{sizeof(TelemetryBlock)}, l.state_offset, l.telemetry_offset, l.slots_offset,
        l.slot_stride, l.slot_rows_offset, l.slot_mask_offset, l.total_bytes}) {
    h = fnv1a(h, v);
  }
  l.hash = h;
  return l;
}

SegmentSpec segmentSpecFor(const config::Config& cfg) {
  SegmentSpec s;
  s.horizon = cfg.queue.horizon;
  s.dims = cfg.queue.dims;
  s.capacity = cfg.queue.capacity;
  s.joints = static_cast<uint32_t>(cfg.robot.joints.size());
  s.action_hz = cfg.rates.action_hz;
  s.ticks_per_step = cfg.rates.ticks_per_step;
  return s;
}

Result<void> validateHeader(const SegmentHeader& h, size_t mapped, const std::string& name) {
  const std::string where = "shm segment '" + name + "': ";
  if (h.magic != kSegmentMagic) return makeError(where + "bad magic (not a driftd segment)");
  if (h.layout_version != kLayoutVersion) {
    return makeError(where + "layout version " + std::to_string(h.layout_version) +
                     ", this build speaks version " + std::to_string(kLayoutVersion));
  }
  if (h.header_bytes != sizeof(SegmentHeader)) return makeError(where + "header size differs");
  SegmentSpec spec{h.horizon, h.dims, h.capacity, h.joints, h.action_hz, h.ticks_per_step};
  if (auto r = checkSpec(spec); !r) return makeError(where + r.error());
  const SegmentLayout l = computeLayout(spec);
  if (h.layout_hash != l.hash || h.total_bytes != l.total_bytes ||
      h.state_offset != l.state_offset || h.telemetry_offset != l.telemetry_offset ||
      h.slots_offset != l.slots_offset || h.slot_stride != l.slot_stride ||
      h.slot_rows_offset != l.slot_rows_offset || h.slot_mask_offset != l.slot_mask_offset) {
    return makeError(where + "layout hash/offsets differ from this build's layout");
  }
  if (mapped < l.total_bytes) {
    return makeError(where + "segment is " + std::to_string(mapped) + " bytes, layout needs " +
                     std::to_string(l.total_bytes));
  }
  return {};
}

Result<void> checkExistingSegment(const std::string& name) {
  const std::string file = "/dev/shm/" + (name.empty() || name[0] != '/' ? name : name.substr(1));
  const std::string remedy = "; if nothing uses it, remove it (rm " + file +
                             "), or set another queue.shm_name (--shm-name)";
  auto old = base::ShmMapping::open(name, base::ShmAccess::kRead, "shm name");
  if (!old) {
    return makeError("shm name '" + name + "' is taken and cannot be inspected (" + old.error() +
                     ")" + remedy);
  }
  const std::string what = "shm name '" + name + "' is taken by ";
  if (old->size() < sizeof(SegmentHeader)) {
    return makeError(what + "a " + std::to_string(old->size()) +
                     "-byte file, not a drift-rt chunk-queue segment" + remedy);
  }
  const auto* h = reinterpret_cast<const SegmentHeader*>(old->base());  // NOLINT
  if (h->magic != kSegmentMagic) {
    char magic[32];
    std::snprintf(magic, sizeof(magic), "0x%016llx", static_cast<unsigned long long>(h->magic));
    return makeError(what + "a file that is not a drift-rt chunk-queue segment (magic " + magic +
                     ")" + remedy);
  }
  if (h->layout_version != kLayoutVersion || h->header_bytes != sizeof(SegmentHeader)) {
    return makeError(what + "a drift-rt segment of layout version " +
                     std::to_string(h->layout_version) + " (this build speaks version " +
                     std::to_string(kLayoutVersion) + ")" + remedy);
  }
  if (h->total_bytes != old->size()) {
    return makeError(what + "a drift-rt segment whose size (" + std::to_string(old->size()) +
                     " bytes) disagrees with its header (" + std::to_string(h->total_bytes) +
                     " bytes)" + remedy);
  }
  const uint32_t pid = h->owner_pid;
  if (pid == static_cast<uint32_t>(::getpid()) || !base::processAlive(pid)) return {};
  const std::string comm = base::processName(pid);
  if (comm == kDaemonProcessName || base::runsSameExecutable(pid)) {
    return makeError("shm segment '" + name + "' belongs to a running driftd (pid " +
                     std::to_string(pid) + "); stop it first or set another queue.shm_name");
  }
  // The pid lives on in another program: its driftd died and the kernel reused the pid.
  return {};
}

Result<ShmSegment> ShmSegment::create(const std::string& name, const SegmentSpec& spec,
                                      const CreateOptions& opts) {
  if (auto r = checkSpec(spec); !r) return makeError(r.error());
  const SegmentLayout lay = computeLayout(spec);
  auto map =
      base::ShmMapping::create(name, lay.total_bytes, opts, "shm segment", checkExistingSegment);
  if (!map) return makeError(map.error());
  initialise(map->base(), spec, lay);
  return ShmSegment(std::move(map.value()));
}

Result<ShmSegment> ShmSegment::open(const std::string& name, bool writable,
                                    const SegmentSpec* expected) {
  auto map =
      base::ShmMapping::open(name, writable ? base::ShmAccess::kWrite : base::ShmAccess::kRead,
                             "shm segment", sizeof(SegmentHeader));
  if (!map) return makeError(map.error());
  const size_t bytes = map->size();
  ShmSegment seg(std::move(map.value()));
  const auto* h = seg.header();
  if (h->ready.load(std::memory_order_acquire) != 1) {
    return makeError("shm segment '" + name + "' is not initialised yet");
  }
  if (auto r = validateHeader(*h, bytes, name); !r) return makeError(r.error());
  if (expected != nullptr && (expected->horizon != h->horizon || expected->dims != h->dims ||
                              expected->capacity != h->capacity || expected->joints != h->joints)) {
    return makeError("shm segment '" + name + "' has H=" + std::to_string(h->horizon) +
                     " D=" + std::to_string(h->dims) + " capacity=" + std::to_string(h->capacity) +
                     " joints=" + std::to_string(h->joints) + ", expected H=" +
                     std::to_string(expected->horizon) + " D=" + std::to_string(expected->dims) +
                     " capacity=" + std::to_string(expected->capacity) +
                     " joints=" + std::to_string(expected->joints));
  }
  return seg;
}

Result<ShmSegment> ShmSegment::createAnonymous(const SegmentSpec& spec) {
  if (auto r = checkSpec(spec); !r) return makeError(r.error());
  const SegmentLayout lay = computeLayout(spec);
  auto map = base::ShmMapping::anonymous(lay.total_bytes, "segment");
  if (!map) return makeError(map.error());
  initialise(map->base(), spec, lay);
  return ShmSegment(std::move(map.value()));
}

const char* toString(RejectReason r) {
  switch (r) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kBadDims:
      return "bad_dims";
    case RejectReason::kTooManyRows:
      return "too_many_rows";
    case RejectReason::kEmpty:
      return "empty";
    case RejectReason::kInPast:
      return "in_past";
    case RejectReason::kStaleEpoch:
      return "stale_epoch";
    case RejectReason::kBadPrefix:
      return "bad_prefix";
    case RejectReason::kNoLease:
      return "no_lease";
    case RejectReason::kTorn:
      return "torn";
    case RejectReason::kBadSlot:
      return "bad_slot";
    case RejectReason::kLate:
      return "late";
    case RejectReason::kSuperseded:
      return "superseded";
    case RejectReason::kBadMask:
      return "bad_mask";
    case RejectReason::kOutOfLimits:
      return "out_of_limits";
  }
  return "unknown";
}

const char* toString(Lifecycle s) {
  switch (s) {
    case Lifecycle::kUnconfigured:
      return "unconfigured";
    case Lifecycle::kInactive:
      return "inactive";
    case Lifecycle::kActive:
      return "active";
    case Lifecycle::kFault:
      return "fault";
  }
  return "unknown";
}

const char* toString(FaultCode f) {
  switch (f) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kEstop:
      return "estop";
    case FaultCode::kOverruns:
      return "overruns";
    case FaultCode::kHalFault:
      return "hal_fault";
    case FaultCode::kHalStale:
      return "hal_stale";
    case FaultCode::kNonFinite:
      return "non_finite";
    case FaultCode::kTrackingError:
      return "tracking_error";
    case FaultCode::kHalWrite:
      return "hal_write";
  }
  return "unknown";
}

const char* toString(GovernorMode m) {
  switch (m) {
    case GovernorMode::kReleased:
      return "released";
    case GovernorMode::kHold:
      return "hold";
    case GovernorMode::kSlow:
      return "slow";
    case GovernorMode::kSync:
      return "sync";
  }
  return "unknown";
}

}  // namespace drift::rt
