#pragma once
// JointNameMap: maps the robot's configured joints to positions in a message that names its
// joints (sensor_msgs/JointState), strictly by name. A configured joint missing from the
// message or a duplicate name is an error that lists the offending names; joints in the
// message that are not configured are an error too unless `allow_extra` (then listed by
// extras()). Non-RT (built by the DDS receive thread and at activation).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.hpp"

namespace drift::hal {

class JointNameMap {
 public:
  JointNameMap() = default;
  // wanted: robot joint names in config order; wire: names in message order.
  static Result<JointNameMap> build(const std::vector<std::string>& wanted,
                                    const std::vector<std::string_view>& wire,
                                    bool allow_extra = false);

  // Message index of robot joint i.
  uint32_t wireIndex(uint32_t i) const { return index_[i]; }
  size_t size() const { return index_.size(); }
  // Names in the message that are not configured, in message order (allow_extra only).
  const std::vector<std::string>& extras() const { return extras_; }
  // True when `wire` names exactly the joints this map was built from, in the same order.
  bool sameWire(const std::vector<std::string_view>& wire) const;

 private:
  std::vector<uint32_t> index_;
  std::vector<std::string> wire_;
  std::vector<std::string> extras_;
};

}  // namespace drift::hal
