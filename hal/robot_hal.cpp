#include "hal/robot_hal.hpp"

namespace drift::hal {

const char* toString(HalStatus s) {
  switch (s) {
    case HalStatus::kOk:
      return "ok";
    case HalStatus::kNoData:
      return "no_data";
    case HalStatus::kStale:
      return "stale";
    case HalStatus::kError:
      return "error";
    case HalStatus::kFault:
      return "fault";
  }
  return "?";
}

}  // namespace drift::hal
