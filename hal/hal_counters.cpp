#include "hal/hal_counters.hpp"

#include <algorithm>

namespace drift::hal {

const char* toString(HalCounterKind k) {
  switch (k) {
    case HalCounterKind::kCount:
      return "count";
    case HalCounterKind::kGauge:
      return "gauge";
    case HalCounterKind::kRecovery:
      return "recovery";
    case HalCounterKind::kTraffic:
      return "traffic";
  }
  return "?";
}

bool HalCounterList::addEntry(std::string_view name, const void* p, Loader load,
                              HalCounterKind kind) {
  const bool dup =
      std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.name == name; });
  if (name.empty() || name.size() > kNameMax || dup) {
    refused_.emplace_back(name);
    return false;
  }
  entries_.push_back({std::string(name), p, load, kind});
  return true;
}

}  // namespace drift::hal
