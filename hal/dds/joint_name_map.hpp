#pragma once
// JointNameMap: maps the robot's configured joints to positions in a message that names its
// joints (sensor_msgs/JointState), strictly by name. A configured joint missing from the
// message, a joint in the message that is not configured, or a duplicate name is an error that
// lists the offending names. Non-RT (built by the DDS receive thread and at activation).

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
                                    const std::vector<std::string_view>& wire);

  // Message index of robot joint i.
  uint32_t wireIndex(uint32_t i) const { return index_[i]; }
  size_t size() const { return index_.size(); }
  // True when `wire` names exactly the joints this map was built from, in the same order.
  bool sameWire(const std::vector<std::string_view>& wire) const;

 private:
  std::vector<uint32_t> index_;
  std::vector<std::string> wire_;
};

}  // namespace drift::hal
