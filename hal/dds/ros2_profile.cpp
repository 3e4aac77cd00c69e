// ros2_control forward command profile: std_msgs/Float64MultiArray positions on
// rt/<controller>/commands (in the controller's joint order), sensor_msgs/JointState on
// rt/joint_states (matched to the robot's joints by name, never by position).

#include <atomic>
#include <cstring>
#include <limits>
#include <mutex>
#include <string_view>

#include "hal/dds/joint_name_map.hpp"
#include "hal/dds/wire_profile.hpp"
#include "ros2_msgs.h"

namespace drift::hal {

namespace {

class Ros2Profile final : public WireProfile {
 public:
  Ros2Profile(const DdsHalConfig& cfg, const config::RobotConfig& robot,
              const std::vector<std::string>& wire_names)
      : n_(static_cast<uint32_t>(robot.joints.size())) {
    for (const auto& j : robot.joints) {
      names_.push_back(j.name);
      kp_.push_back(j.kp);
      kd_.push_back(j.kd);
    }
    // Controller order -> robot index (configuration validated that it is a permutation).
    for (const auto& cj : cfg.command_joints) {
      for (uint32_t i = 0; i < n_; ++i) {
        if (names_[i] == cj) cmd_order_.push_back(i);
      }
    }
    cmd_data_.assign(n_, 0.0);
    // Robot side: the order the peer publishes its JointState in.
    wire_names_ = wire_names.empty() ? names_ : wire_names;
    for (const auto& w : wire_names_) {
      uint32_t idx = UINT32_MAX;
      for (uint32_t i = 0; i < n_; ++i) {
        if (names_[i] == w) idx = i;
      }
      wire_from_robot_.push_back(idx);  // UINT32_MAX: an extra joint the robot does not have
    }
    for (auto& w : wire_names_)
      wire_name_ptrs_.push_back(w.data());
    const size_t m = wire_names_.size();
    st_q_.assign(m, 0.0);
    st_dq_.assign(m, 0.0);
    st_tau_.assign(m, 0.0);
  }

  const dds_topic_descriptor_t* commandType() const override {
    return &std_msgs_msg_dds__Float64MultiArray__desc;
  }
  const dds_topic_descriptor_t* stateType() const override {
    return &sensor_msgs_msg_dds__JointState__desc;
  }
  bool supportsDamp() const override { return false; }
  bool supports(Injection inj) const override {
    return inj == Injection::kNone || inj == Injection::kWrongSize;
  }

  const void* encodeCommand(const Command& cmd, const CommandMeta&) override {
    // Position interface only: damp/disabled cannot be expressed; the executor then commands
    // a hold pose in kPosition mode (capabilities().damp is false for this profile).
    for (uint32_t k = 0; k < cmd_order_.size(); ++k)
      cmd_data_[k] = cmd.position[cmd_order_[k]];
    std::memset(&cmd_msg_, 0, sizeof(cmd_msg_));
    cmd_msg_.data._buffer = cmd_data_.data();
    cmd_msg_.data._length = cmd_msg_.data._maximum = static_cast<uint32_t>(cmd_data_.size());
    cmd_msg_.data._release = false;
    return &cmd_msg_;
  }

  Verdict decodeState(const void* sample, RobotState& out, StateMeta& meta) override {
    const auto& js = *static_cast<const sensor_msgs_msg_dds__JointState_*>(sample);
    const uint32_t m = js.name._length;
    if (js.position._length != m || (js.velocity._length != 0 && js.velocity._length != m) ||
        (js.effort._length != 0 && js.effort._length != m)) {
      return Verdict::kWrongSize;
    }
    wire_view_.clear();
    for (uint32_t k = 0; k < m; ++k) {
      wire_view_.emplace_back(js.name._buffer[k] ? js.name._buffer[k] : "");
    }
    if (!have_map_ || !map_.sameWire(wire_view_)) {
      // Extra joints (a gripper the broadcaster publishes too) are ignored; missing ones are an
      // error naming them.
      auto r = JointNameMap::build(names_, wire_view_, true);
      if (!r) {
        std::lock_guard lock(err_mutex_);
        error_ = r.error();
        have_map_ = false;
        return Verdict::kBadNames;
      }
      map_ = std::move(r.value());
      have_map_ = true;
      std::string extras;
      for (const auto& x : map_.extras())
        extras += (extras.empty() ? "" : ", ") + x;
      std::lock_guard lock(err_mutex_);
      extra_names_ = extras;
      // relaxed: a stand-alone count; the names are published under err_mutex_.
      extra_count_.store(static_cast<uint32_t>(map_.extras().size()), std::memory_order_relaxed);
    }
    out.joints = n_;
    for (uint32_t i = 0; i < n_; ++i) {
      const uint32_t k = map_.wireIndex(i);
      out.position[i] = js.position._buffer[k];
      out.velocity[i] = js.velocity._length ? js.velocity._buffer[k] : 0.0;
      out.effort[i] = js.effort._length ? js.effort._buffer[k] : 0.0;
    }
    meta.has_stamp = true;
    meta.source_stamp_ns =
        static_cast<int64_t>(js.header.stamp.sec) * 1'000'000'000LL + js.header.stamp.nanosec;
    return Verdict::kOk;
  }

  std::string mappingError() const override {
    std::lock_guard lock(err_mutex_);
    return error_;
  }
  uint32_t extraJoints() const override {
    return extra_count_.load(std::memory_order_relaxed);  // relaxed: stand-alone count
  }
  std::string extraJointNames() const override {
    std::lock_guard lock(err_mutex_);
    return extra_names_;
  }

  Verdict decodeCommand(const void* sample, Command& out, CommandMeta&) override {
    const auto& c = *static_cast<const std_msgs_msg_dds__Float64MultiArray_*>(sample);
    if (c.data._length != cmd_order_.size()) return Verdict::kWrongSize;
    out.joints = n_;
    out.mode = CommandMode::kPosition;
    for (uint32_t k = 0; k < cmd_order_.size(); ++k) {
      const uint32_t i = cmd_order_[k];
      out.position[i] = c.data._buffer[k];
      out.velocity[i] = 0.0;
      out.effort[i] = 0.0;
      // The robot's own position loop (ros2_control hardware) uses its configured gains.
      out.kp[i] = kp_[i];
      out.kd[i] = kd_[i];
    }
    return Verdict::kOk;
  }

  const void* encodeState(const RobotState& st, const StateMeta& meta, Injection inj) override {
    for (size_t k = 0; k < wire_from_robot_.size(); ++k) {
      const uint32_t i = wire_from_robot_[k];
      st_q_[k] = i == UINT32_MAX ? 0.0 : st.position[i];
      st_dq_[k] = i == UINT32_MAX ? 0.0 : st.velocity[i];
      // A joint the robot config does not have (a gripper): no effort sensing, so NaN, as
      // joint_state_broadcaster publishes it.
      st_tau_[k] = i == UINT32_MAX ? std::numeric_limits<double>::quiet_NaN() : st.effort[i];
    }
    std::memset(&js_, 0, sizeof(js_));
    js_.header.stamp.sec = static_cast<int32_t>(meta.source_stamp_ns / 1'000'000'000LL);
    js_.header.stamp.nanosec = static_cast<uint32_t>(meta.source_stamp_ns % 1'000'000'000LL);
    js_.header.frame_id = empty_;
    const auto m = static_cast<uint32_t>(wire_names_.size());
    js_.name._buffer = wire_name_ptrs_.data();
    js_.name._length = js_.name._maximum = m;
    auto seq = [](dds_sequence_double& s, std::vector<double>& v, uint32_t len) {
      s._buffer = v.data();
      s._length = s._maximum = len;
      s._release = false;
    };
    seq(js_.position, st_q_, inj == Injection::kWrongSize && m > 0 ? m - 1 : m);
    seq(js_.velocity, st_dq_, m);
    seq(js_.effort, st_tau_, m);
    return &js_;
  }

 private:
  uint32_t n_;
  std::vector<std::string> names_;
  std::vector<double> kp_, kd_;
  std::vector<uint32_t> cmd_order_;
  // Daemon send thread only.
  std::vector<double> cmd_data_;
  std_msgs_msg_dds__Float64MultiArray_ cmd_msg_{};
  // Daemon receive thread only (error_ also read by activate(), under err_mutex_).
  std::vector<std::string_view> wire_view_;
  JointNameMap map_;
  bool have_map_ = false;
  mutable std::mutex err_mutex_;
  std::string error_;
  std::string extra_names_;
  std::atomic<uint32_t> extra_count_{0};  // relaxed: stand-alone count (see extraJoints())
  // Robot side (peer thread only).
  std::vector<std::string> wire_names_;
  std::vector<uint32_t> wire_from_robot_;
  std::vector<char*> wire_name_ptrs_;
  std::vector<double> st_q_, st_dq_, st_tau_;
  sensor_msgs_msg_dds__JointState_ js_{};
  char empty_[1] = {'\0'};
};

}  // namespace

std::unique_ptr<WireProfile> makeRos2Profile(const DdsHalConfig& cfg,
                                             const config::RobotConfig& robot,
                                             const std::vector<std::string>& wire_joint_names) {
  return std::make_unique<Ros2Profile>(cfg, robot, wire_joint_names);
}

}  // namespace drift::hal
