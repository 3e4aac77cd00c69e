// drift native profile: drift::msg::NativeCommand / NativeState (comms/dds/idl/drift_msgs.idl)
// with sequence numbers, source timestamps and the echo of the last applied command, for
// robots we control end to end (and for the round-trip benchmark).

#include <cstring>

#include "drift_msgs.h"
#include "hal/dds/wire_profile.hpp"

namespace drift::hal {

namespace {

static_assert(drift_msg_kMaxJoints == config::kMaxJoints, "IDL capacity must match kMaxJoints");

class NativeProfile final : public WireProfile {
 public:
  explicit NativeProfile(const config::RobotConfig& robot)
      : n_(static_cast<uint32_t>(robot.joints.size())) {}

  const dds_topic_descriptor_t* commandType() const override {
    return &drift_msg_NativeCommand_desc;
  }
  const dds_topic_descriptor_t* stateType() const override { return &drift_msg_NativeState_desc; }
  bool supportsDamp() const override { return true; }
  bool supports(Injection inj) const override {
    return inj == Injection::kNone || inj == Injection::kWrongSize;
  }

  const void* encodeCommand(const Command& cmd, const CommandMeta& meta) override {
    cmd_.seq = meta.seq;
    cmd_.source_stamp_ns = meta.stamp_ns;
    cmd_.mode = static_cast<uint8_t>(cmd.mode);
    cmd_.joints = n_;
    std::memcpy(cmd_.position, cmd.position.data(), n_ * sizeof(double));
    std::memcpy(cmd_.velocity, cmd.velocity.data(), n_ * sizeof(double));
    std::memcpy(cmd_.effort, cmd.effort.data(), n_ * sizeof(double));
    std::memcpy(cmd_.kp, cmd.kp.data(), n_ * sizeof(double));
    std::memcpy(cmd_.kd, cmd.kd.data(), n_ * sizeof(double));
    return &cmd_;
  }

  Verdict decodeState(const void* sample, RobotState& out, StateMeta& meta) override {
    const auto& s = *static_cast<const drift_msg_NativeState*>(sample);
    if (s.joints != n_) return Verdict::kWrongSize;
    out.joints = n_;
    std::memcpy(out.position.data(), s.position, n_ * sizeof(double));
    std::memcpy(out.velocity.data(), s.velocity, n_ * sizeof(double));
    std::memcpy(out.effort.data(), s.effort, n_ * sizeof(double));
    meta.has_seq = true;
    meta.seq = s.seq;
    meta.has_stamp = true;
    meta.source_stamp_ns = s.source_stamp_ns;
    meta.command_seq = s.command_seq;
    meta.command_stamp_ns = s.command_stamp_ns;
    meta.fault = s.fault;
    return Verdict::kOk;
  }

  Verdict decodeCommand(const void* sample, Command& out, CommandMeta& meta) override {
    const auto& c = *static_cast<const drift_msg_NativeCommand*>(sample);
    if (c.joints != n_) return Verdict::kWrongSize;
    if (c.mode > static_cast<uint8_t>(CommandMode::kDisabled)) return Verdict::kBadHeader;
    out.joints = n_;
    out.mode = static_cast<CommandMode>(c.mode);
    std::memcpy(out.position.data(), c.position, n_ * sizeof(double));
    std::memcpy(out.velocity.data(), c.velocity, n_ * sizeof(double));
    std::memcpy(out.effort.data(), c.effort, n_ * sizeof(double));
    std::memcpy(out.kp.data(), c.kp, n_ * sizeof(double));
    std::memcpy(out.kd.data(), c.kd, n_ * sizeof(double));
    meta.seq = c.seq;
    meta.stamp_ns = c.source_stamp_ns;
    return Verdict::kOk;
  }

  const void* encodeState(const RobotState& st, const StateMeta& meta, Injection inj) override {
    state_.seq = meta.seq;
    state_.source_stamp_ns = meta.source_stamp_ns;
    state_.command_seq = meta.command_seq;
    state_.command_stamp_ns = meta.command_stamp_ns;
    state_.fault = meta.fault;
    state_.joints = inj == Injection::kWrongSize ? n_ + 1 : n_;
    std::memcpy(state_.position, st.position.data(), n_ * sizeof(double));
    std::memcpy(state_.velocity, st.velocity.data(), n_ * sizeof(double));
    std::memcpy(state_.effort, st.effort.data(), n_ * sizeof(double));
    return &state_;
  }

 private:
  uint32_t n_;
  drift_msg_NativeCommand cmd_{};  // daemon send thread only
  drift_msg_NativeState state_{};  // peer thread only
};

}  // namespace

std::unique_ptr<WireProfile> makeNativeProfile(const DdsHalConfig&,
                                               const config::RobotConfig& robot) {
  return std::make_unique<NativeProfile>(robot);
}

}  // namespace drift::hal
