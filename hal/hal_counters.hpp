#pragma once
// HalCounterList: the counters a HAL exposes to telemetry, by name.
//
// A HAL keeps its counters where it already updates them (std::atomic fields of its own structs,
// bumped RT-safely by whichever thread owns each one) and, once after configure(), lists them
// here: one add() per counter, with a name and a kind. The daemon copies every listed value into
// the shm telemetry block (fixed-size name + value slots, docs/queue.md "HAL counters") from its
// non-RT supervisor thread; driftctl, the JSON report, the status line and the diagnostics read
// them there. Nothing in the list allocates or locks after setup: value() is one relaxed load.
//
//   void describeCounters(HalCounterList& out) const override {
//     out.add("dds.bad_crc", ctr_->bad_crc);                           // anomaly count
//     out.add("dds.samples_received", ctr_->received, HalCounterKind::kTraffic);
//     out.add("dds.recoveries", ctr_->recoveries, HalCounterKind::kRecovery);
//   }
//
// The registered atomics must live as long as the HAL object (the daemon reads them until the
// HAL is destroyed, after deactivate()).
//
// Thread contract: add() from the owner thread during setup; value() from any thread.

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace drift::hal {

enum class HalCounterKind : uint8_t {
  kCount = 0,     // monotonic count of something going wrong (drops, refusals, errors): shown
                  // on the status line once non-zero
  kGauge = 1,     // a current value or state code (may go down; signed)
  kRecovery = 2,  // monotonic count of recoveries the HAL does not log itself: the daemon logs
                  // each rise once (rate-limited), the status line shows it
  kTraffic = 3,   // monotonic count of normal traffic (frames, samples, commands)
};
const char* toString(HalCounterKind k);

class HalCounterList {
 public:
  // Longest name a telemetry slot holds (docs/queue.md); add() refuses a longer one.
  static constexpr size_t kNameMax = 47;

  // Lists one counter. Integral atomics of any width (bool, uint8 ... int64); a signed value is
  // exported as its two's-complement uint64. Returns false (and lists nothing) for an empty,
  // too long or duplicate name.
  template <class T>
  bool add(std::string_view name, const std::atomic<T>& v,
           HalCounterKind kind = HalCounterKind::kCount) {
    static_assert(std::is_integral_v<T>, "HAL counters are integers");
    static_assert(std::atomic<T>::is_always_lock_free);
    return addEntry(name, &v, &loadAs<T>, kind);
  }

  size_t size() const { return entries_.size(); }
  const std::string& name(size_t i) const { return entries_[i].name; }
  HalCounterKind kind(size_t i) const { return entries_[i].kind; }
  // RT-safe: the counter's current value (relaxed: each counter is an independent statistic).
  uint64_t value(size_t i) const noexcept { return entries_[i].load(entries_[i].ptr); }
  // Names refused by add() (too long, duplicate), for the daemon's start-up warning.
  const std::vector<std::string>& refused() const { return refused_; }

 private:
  using Loader = uint64_t (*)(const void*) noexcept;
  struct Entry {
    std::string name;
    const void* ptr;
    Loader load;
    HalCounterKind kind;
  };
  template <class T>
  static uint64_t loadAs(const void* p) noexcept {
    // relaxed: see value().
    const T v = static_cast<const std::atomic<T>*>(p)->load(std::memory_order_relaxed);
    if constexpr (std::is_signed_v<T>) {
      return static_cast<uint64_t>(static_cast<int64_t>(v));
    } else {
      return static_cast<uint64_t>(v);
    }
  }
  bool addEntry(std::string_view name, const void* p, Loader load, HalCounterKind kind);

  std::vector<Entry> entries_;
  std::vector<std::string> refused_;
};

}  // namespace drift::hal
