#pragma once
// WireProfile: how one robot family's messages carry drift's Command and RobotState. Both
// sides of the wire are here, so the daemon's HAL and the test peer (which plays the robot)
// share one definition of the encoding:
//   daemon side: encodeCommand() on the DDS send thread, decodeState() on the receive thread;
//   robot side:  decodeCommand() and encodeState() on the peer's loop thread.
// Each side is used by one thread only; the one value passed between the two daemon-side
// threads (Unitree's mode_machine echo) is an atomic inside the profile.
// Implementations: unitree_hg, unitree_go (unitree_profile.cpp), ros2_control
// (ros2_profile.cpp), drift_native (native_profile.cpp).

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hal/dds/dds_hal_config.hpp"
#include "hal/robot_hal.hpp"

namespace drift::hal {

// Why a received sample was rejected (each is counted separately).
enum class Verdict : uint8_t { kOk, kBadCrc, kBadHeader, kWrongSize, kNan, kBadNames };
const char* toString(Verdict v);

// Malformations the peer can put into the state it publishes (robot side).
enum class Injection : uint8_t { kNone, kBadCrc, kBadHeader, kWrongSize };

struct CommandMeta {
  uint64_t seq = 0;      // daemon's command sequence number (native only on the wire)
  int64_t stamp_ns = 0;  // CLOCK_MONOTONIC when the RT thread wrote it
};

struct StateMeta {
  bool has_seq = false;
  uint64_t seq = 0;
  bool has_stamp = false;
  int64_t source_stamp_ns = 0;  // robot clock (native stamp, JointState header, Unitree tick)
  uint64_t command_seq = 0;     // native: last command the robot applied
  int64_t command_stamp_ns = 0;
  uint32_t fault = 0;  // native: robot-side fault bits
};

class WireProfile {
 public:
  virtual ~WireProfile() = default;
  virtual const dds_topic_descriptor_t* commandType() const = 0;
  virtual const dds_topic_descriptor_t* stateType() const = 0;
  virtual bool supportsDamp() const = 0;
  virtual bool supports(Injection inj) const = 0;

  // Daemon side. The returned sample stays valid until the next call.
  virtual const void* encodeCommand(const Command& cmd, const CommandMeta& meta) = 0;
  // `sample` is a zero-initialised (padding included) deserialised state.
  virtual Verdict decodeState(const void* sample, RobotState& out, StateMeta& meta) = 0;
  // Last by-name mapping error (ros2_control), empty if none.
  virtual std::string mappingError() const { return {}; }
  // Joints the state message names that the robot config does not have (ros2_control: the
  // broadcaster publishes every joint, a gripper's too). They are ignored. Any thread.
  virtual uint32_t extraJoints() const { return 0; }
  virtual std::string extraJointNames() const { return {}; }

  // Robot side.
  virtual Verdict decodeCommand(const void* sample, Command& out, CommandMeta& meta) = 0;
  virtual const void* encodeState(const RobotState& s, const StateMeta& meta, Injection inj) = 0;
};

// `wire_joint_names`: robot side only, the joint order the peer publishes (ros2_control);
// empty = the robot's configured order.
std::unique_ptr<WireProfile> makeWireProfile(const DdsHalConfig& cfg,
                                             const config::RobotConfig& robot,
                                             const std::vector<std::string>& wire_joint_names = {});

// Profile factories (one per implementation file).
std::unique_ptr<WireProfile> makeUnitreeProfile(const DdsHalConfig& cfg,
                                                const config::RobotConfig& robot);
std::unique_ptr<WireProfile> makeRos2Profile(const DdsHalConfig& cfg,
                                             const config::RobotConfig& robot,
                                             const std::vector<std::string>& wire_joint_names);
std::unique_ptr<WireProfile> makeNativeProfile(const DdsHalConfig& cfg,
                                               const config::RobotConfig& robot);

}  // namespace drift::hal
