#include "hal/dds/wire_profile.hpp"

namespace drift::hal {

const char* toString(Verdict v) {
  switch (v) {
    case Verdict::kOk:
      return "ok";
    case Verdict::kBadCrc:
      return "bad_crc";
    case Verdict::kBadHeader:
      return "bad_header";
    case Verdict::kWrongSize:
      return "wrong_size";
    case Verdict::kNan:
      return "nan";
    case Verdict::kBadNames:
      return "bad_names";
  }
  return "?";
}

std::unique_ptr<WireProfile> makeWireProfile(const DdsHalConfig& cfg,
                                             const config::RobotConfig& robot,
                                             const std::vector<std::string>& wire_joint_names) {
  switch (cfg.profile) {
    case WireProfileKind::kUnitreeHg:
    case WireProfileKind::kUnitreeGo:
      return makeUnitreeProfile(cfg, robot);
    case WireProfileKind::kRos2Control:
      return makeRos2Profile(cfg, robot, wire_joint_names);
    case WireProfileKind::kDriftNative:
      return makeNativeProfile(cfg, robot);
  }
  return nullptr;
}

}  // namespace drift::hal
