#pragma once
// QoS profiles of drift's DDS endpoints and their YAML form.
//
//   command   best-effort, keep-last 1, volatile: a late command is worth nothing, the next
//             tick replaces it; nothing may queue up behind a slow reader.
//   state     best-effort, keep-last 1, volatile: only the newest state matters. A best-effort
//             reader matches both best-effort and reliable writers.
//   telemetry reliable, keep-last 10, volatile: the ROS 2 default profile, so `ros2 topic echo`
//             and dashboards (reliable readers) match.
// A reliable reader does not match a best-effort writer (DDS request/offer rule), which is why
// the ROS 2 profile publishes its commands reliable by default (ros2_control's forward command
// controller subscribes with a reliable QoS).

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>

#include "base/result.hpp"
#include "config/hal_dds.hpp"

namespace drift::comms::dds {

// The value types and their YAML form (`qos: {reliability, depth, durability}`) are part of the
// configuration schema: config/hal_dds.hpp owns them, this layer maps them onto Cyclone.
using QosProfile = config::DdsQosProfile;
using Reliability = config::DdsReliability;
using Durability = config::DdsDurability;
using QosSpec = config::DdsQos;

inline QosSpec defaultQos(QosProfile p) {
  return config::defaultDdsQos(p);
}

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr makeQos(const QosSpec& spec);
// Reads the QoS an entity actually has (tests, diagnostics).
Result<QosSpec> entityQos(dds_entity_t e);

const char* toString(Reliability r);
std::string describe(const QosSpec& q);

}  // namespace drift::comms::dds
