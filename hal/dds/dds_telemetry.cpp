#include "hal/dds/dds_telemetry.hpp"

#include "hal/dds/dds_hal_config.hpp"

namespace drift::hal {

Result<comms::dds::TelemetryConfig> ddsTelemetryConfig(const config::Config& cfg) {
  if (cfg.hal.type != "dds") {
    return makeError(cfg.file + ": DDS telemetry needs hal.type dds (for its domain and config)");
  }
  const auto& dds = cfg.hal.dds;
  if (!dds) return makeError(cfg.file + ": DDS telemetry needs a hal.dds section");
  comms::dds::TelemetryConfig t;
  t.participant = dds->participant;
  for (const auto& j : cfg.robot.joints)
    t.joint_names.push_back(j.name);
  t.frame_id = cfg.robot.name;
  if (dds->profile == WireProfileKind::kRos2Control || t.joint_states_topic == dds->state_topic) {
    t.joint_states_topic = "rt/drift/joint_states";
  }
  return t;
}

}  // namespace drift::hal
