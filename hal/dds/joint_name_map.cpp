#include "hal/dds/joint_name_map.hpp"

#include <map>

namespace drift::hal {

Result<JointNameMap> JointNameMap::build(const std::vector<std::string>& wanted,
                                         const std::vector<std::string_view>& wire,
                                         bool allow_extra) {
  std::map<std::string_view, uint32_t> pos;
  std::string dup;
  for (uint32_t k = 0; k < wire.size(); ++k) {
    if (!pos.emplace(wire[k], k).second) dup += (dup.empty() ? "" : ", ") + std::string(wire[k]);
  }
  if (!dup.empty()) return makeError("joint names appear more than once in the message: " + dup);
  JointNameMap m;
  std::string missing;
  for (const auto& w : wanted) {
    auto it = pos.find(w);
    if (it == pos.end()) {
      missing += (missing.empty() ? "" : ", ") + w;
      continue;
    }
    m.index_.push_back(it->second);
    pos.erase(it);
  }
  std::string extra;
  if (allow_extra) {
    for (auto w : wire) {
      if (pos.count(w) != 0) m.extras_.emplace_back(w);
    }
  } else {
    for (const auto& [name, k] : pos)
      extra += (extra.empty() ? "" : ", ") + std::string(name);
  }
  if (!missing.empty() || !extra.empty()) {
    std::string msg = "joint names do not match the configured robot:";
    if (!missing.empty()) msg += " missing from the message: " + missing + ";";
    if (!extra.empty()) msg += " not configured (extra): " + extra + ";";
    return makeError(msg);
  }
  for (auto w : wire)
    m.wire_.emplace_back(w);
  return m;
}

bool JointNameMap::sameWire(const std::vector<std::string_view>& wire) const {
  if (wire.size() != wire_.size()) return false;
  for (size_t k = 0; k < wire.size(); ++k) {
    if (wire[k] != wire_[k]) return false;
  }
  return true;
}

}  // namespace drift::hal
