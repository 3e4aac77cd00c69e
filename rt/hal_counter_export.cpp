#include "rt/hal_counter_export.hpp"

#include <algorithm>
#include <cstring>

namespace drift::rt {

std::vector<std::string> HalCounterExport::attach(TelemetryBlock& t, const hal::RobotHal& hal) {
  t_ = &t;
  list_ = hal::HalCounterList{};
  hal.describeCounters(list_);
  std::vector<std::string> refused = list_.refused();
  HalCounterTable& tab = t.hal;
  n_ = std::min<size_t>(list_.size(), kHalCounterSlots);
  for (size_t i = n_; i < list_.size(); ++i)
    refused.push_back(list_.name(i));
  const std::string hal_name = hal.name();
  std::memset(tab.hal_name, 0, sizeof tab.hal_name);
  std::memcpy(tab.hal_name, hal_name.data(), std::min(hal_name.size(), sizeof tab.hal_name - 1));
  for (size_t i = 0; i < n_; ++i) {
    HalCounterSlot& s = tab.slots[i];
    std::memset(s.name, 0, sizeof s.name);
    std::memcpy(s.name, list_.name(i).data(), list_.name(i).size());  // <= kNameMax, checked
    s.kind = static_cast<uint32_t>(list_.kind(i));
    s.value.store(list_.value(i), std::memory_order_relaxed);  // relaxed: see the struct
  }
  tab.capacity = kHalCounterSlots;
  // relaxed: a statistic of its own.
  tab.refused.store(static_cast<uint32_t>(refused.size()), std::memory_order_relaxed);
  pending_.assign(n_, Pending{});
  for (size_t i = 0; i < n_; ++i)
    pending_[i].logged_value = list_.value(i);
  // release: the names and kinds above are visible to a reader that acquire-loads count.
  tab.count.store(static_cast<uint32_t>(n_), std::memory_order_release);
  return refused;
}

std::vector<HalCounterExport::Recovery> HalCounterExport::update(int64_t now_ns) {
  std::vector<Recovery> out;
  if (t_ == nullptr) return out;
  HalCounterTable& tab = t_->hal;
  for (size_t i = 0; i < n_; ++i) {
    const uint64_t v = list_.value(i);
    tab.slots[i].value.store(v, std::memory_order_relaxed);  // relaxed: see the struct
    if (list_.kind(i) != hal::HalCounterKind::kRecovery) continue;
    Pending& p = pending_[i];
    if (v <= p.logged_value) continue;
    if (p.last_log_ns != 0 && now_ns - p.last_log_ns < kRecoveryLogPeriodNs) continue;
    out.push_back({list_.name(i), v, v - p.logged_value});
    p.logged_value = v;
    p.last_log_ns = now_ns;
  }
  // relaxed: a progress counter for observers.
  tab.updates.fetch_add(1, std::memory_order_relaxed);
  return out;
}

std::string HalCounterExport::describe(const std::string& hal, const Recovery& r) {
  std::string s = "HAL '" + hal + "' recovered (" + r.name + " = " + std::to_string(r.value);
  if (r.rises > 1) s += ", " + std::to_string(r.rises) + " recoveries since the last line";
  return s + ")";
}

}  // namespace drift::rt
