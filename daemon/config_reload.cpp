#include "daemon/config_reload.hpp"

#include <cstdlib>
#include <set>

namespace drift::daemon {

namespace {

// The one list of live keys: a key path and how its new value reaches the running config.
struct LiveKey {
  const char* path;
  void (*apply)(const config::Config& loaded, config::Config& running);
};

constexpr LiveKey kLiveKeys[] = {
    {"logging.level",
     [](const config::Config& l, config::Config& r) { r.logging.level = l.logging.level; }},
    {"telemetry.status_period_s",
     [](const config::Config& l, config::Config& r) {
       r.telemetry.status_period_s = l.telemetry.status_period_s;
     }},
};

const LiveKey* findLive(const std::string& path) {
  for (const auto& k : kLiveKeys) {
    if (path == k.path) return &k;
  }
  return nullptr;
}

bool asNumber(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

bool sameValue(const std::string& a, const std::string& b) {
  if (a == b) return true;
  double x = 0.0;
  double y = 0.0;
  return asNumber(a, x) && asNumber(b, y) && x == y;
}

}  // namespace

std::vector<std::string> liveKeys() {
  std::vector<std::string> out;
  for (const auto& k : kLiveKeys)
    out.emplace_back(k.path);
  return out;
}

ReloadPlan planReload(const config::Config& running, const config::Config& loaded) {
  const auto& a = running.key_values;
  const auto& b = loaded.key_values;
  std::set<std::string> paths;
  for (const auto& kv : a)
    paths.insert(kv.first);
  for (const auto& kv : b)
    paths.insert(kv.first);
  ReloadPlan plan;
  for (const auto& p : paths) {
    const auto ia = a.find(p);
    const auto ib = b.find(p);
    const bool changed =
        (ia == a.end()) != (ib == b.end()) || (ia != a.end() && !sameValue(ia->second, ib->second));
    if (!changed) continue;
    (findLive(p) != nullptr ? plan.applied : plan.refused).push_back(p);
  }
  return plan;
}

void applyLive(const ReloadPlan& plan, const config::Config& loaded, config::Config& running) {
  for (const auto& p : plan.applied) {
    if (const LiveKey* k = findLive(p)) k->apply(loaded, running);
  }
}

std::string joinKeys(const std::vector<std::string>& keys) {
  std::string s;
  for (const auto& k : keys) {
    if (!s.empty()) s += ", ";
    s += k;
  }
  return s;
}

}  // namespace drift::daemon
