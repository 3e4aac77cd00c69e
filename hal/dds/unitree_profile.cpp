// Unitree low-level profiles: unitree_hg (G1, H1-2; 35 motor slots) and unitree_go (Go2, B2,
// H1; 20 motor slots) on rt/lowcmd + rt/lowstate. Every message carries a CRC over its
// zero-initialised struct (comms/dds/crc32.hpp); a state with a bad CRC is rejected.

#include <atomic>
#include <cmath>
#include <cstring>

#include "comms/dds/crc32.hpp"
#include "hal/dds/wire_profile.hpp"
#include "unitree_go.h"
#include "unitree_hg.h"

namespace drift::hal {

namespace {

using comms::dds::unitreeCrc;

// Go-family stop values: a motor slot commanded with these holds no position/velocity loop.
constexpr float kPosStopF = 2.146e9F;
constexpr float kVelStopF = 16000.0F;
constexpr uint8_t kGoHead0 = 0xFE;
constexpr uint8_t kGoHead1 = 0xEF;
constexpr uint8_t kGoLowLevel = 0xFF;

struct HgTraits {
  using Cmd = unitree_hg_msg_dds__LowCmd_;
  using State = unitree_hg_msg_dds__LowState_;
  static constexpr bool kGo = false;
  static constexpr uint32_t kMotors = 35;
  static constexpr uint8_t kEnable = 1;
  static const dds_topic_descriptor_t* cmdDesc() { return &unitree_hg_msg_dds__LowCmd__desc; }
  static const dds_topic_descriptor_t* stateDesc() { return &unitree_hg_msg_dds__LowState__desc; }
};

struct GoTraits {
  using Cmd = unitree_go_msg_dds__LowCmd_;
  using State = unitree_go_msg_dds__LowState_;
  static constexpr bool kGo = true;
  static constexpr uint32_t kMotors = 20;
  static constexpr uint8_t kEnable = 0x01;  // servo (FOC) mode
  static const dds_topic_descriptor_t* cmdDesc() { return &unitree_go_msg_dds__LowCmd__desc; }
  static const dds_topic_descriptor_t* stateDesc() { return &unitree_go_msg_dds__LowState__desc; }
};

static_assert(sizeof(HgTraits::Cmd::motor_cmd) / sizeof(HgTraits::Cmd::motor_cmd[0]) == 35);
static_assert(sizeof(HgTraits::State::motor_state) / sizeof(HgTraits::State::motor_state[0]) == 35);
static_assert(sizeof(GoTraits::Cmd::motor_cmd) / sizeof(GoTraits::Cmd::motor_cmd[0]) == 20);
static_assert(sizeof(GoTraits::State::motor_state) / sizeof(GoTraits::State::motor_state[0]) == 20);

template <typename Tr>
class UnitreeProfile final : public WireProfile {
 public:
  UnitreeProfile(const DdsHalConfig& cfg, const config::RobotConfig& robot)
      : n_(static_cast<uint32_t>(robot.joints.size())),
        motor_(cfg.motor_index),
        mode_pr_(cfg.mode_pr) {}

  const dds_topic_descriptor_t* commandType() const override { return Tr::cmdDesc(); }
  const dds_topic_descriptor_t* stateType() const override { return Tr::stateDesc(); }
  bool supportsDamp() const override { return true; }
  bool supports(Injection inj) const override {
    return inj == Injection::kNone || inj == Injection::kBadCrc ||
           (Tr::kGo && inj == Injection::kBadHeader);
  }

  const void* encodeCommand(const Command& cmd, const CommandMeta&) override {
    std::memset(&cmd_, 0, sizeof(cmd_));  // the CRC covers padding: it must be zero
    if constexpr (Tr::kGo) {
      cmd_.head[0] = kGoHead0;
      cmd_.head[1] = kGoHead1;
      cmd_.level_flag = kGoLowLevel;
      for (auto& m : cmd_.motor_cmd) {
        m.q = kPosStopF;
        m.dq = kVelStopF;
      }
    } else {
      cmd_.mode_pr = mode_pr_;
      // relaxed: a single byte echoed from the latest state; no other data depends on it.
      cmd_.mode_machine = mode_machine_.load(std::memory_order_relaxed);
    }
    for (uint32_t i = 0; i < n_; ++i) {
      auto& m = cmd_.motor_cmd[motor_[i]];
      switch (cmd.mode) {
        case CommandMode::kPosition:
          m.mode = Tr::kEnable;
          m.q = static_cast<float>(cmd.position[i]);
          m.dq = static_cast<float>(cmd.velocity[i]);
          m.tau = static_cast<float>(cmd.effort[i]);
          m.kp = static_cast<float>(cmd.kp[i]);
          m.kd = static_cast<float>(cmd.kd[i]);
          break;
        case CommandMode::kDamp:
          m.mode = Tr::kEnable;
          m.q = 0.0F;
          m.dq = 0.0F;
          m.tau = 0.0F;
          m.kp = 0.0F;
          m.kd = static_cast<float>(cmd.kd[i]);
          break;
        case CommandMode::kDisabled:
          m.mode = 0;
          break;
      }
    }
    cmd_.crc = unitreeCrc(cmd_);
    return &cmd_;
  }

  Verdict decodeState(const void* sample, RobotState& out, StateMeta& meta) override {
    const auto& s = *static_cast<const typename Tr::State*>(sample);
    if constexpr (Tr::kGo) {
      if (s.head[0] != kGoHead0 || s.head[1] != kGoHead1) return Verdict::kBadHeader;
    }
    if (unitreeCrc(s) != s.crc) return Verdict::kBadCrc;
    out.joints = n_;
    for (uint32_t i = 0; i < n_; ++i) {
      const auto& m = s.motor_state[motor_[i]];
      out.position[i] = m.q;
      out.velocity[i] = m.dq;
      out.effort[i] = m.tau_est;
    }
    meta.has_stamp = true;
    meta.source_stamp_ns = static_cast<int64_t>(s.tick) * 1'000'000;  // tick counts ms
    if constexpr (!Tr::kGo) {
      // relaxed: see encodeCommand.
      mode_machine_.store(s.mode_machine, std::memory_order_relaxed);
    }
    return Verdict::kOk;
  }

  Verdict decodeCommand(const void* sample, Command& out, CommandMeta&) override {
    const auto& c = *static_cast<const typename Tr::Cmd*>(sample);
    if constexpr (Tr::kGo) {
      if (c.head[0] != kGoHead0 || c.head[1] != kGoHead1 || c.level_flag != kGoLowLevel) {
        return Verdict::kBadHeader;
      }
    }
    if (unitreeCrc(c) != c.crc) return Verdict::kBadCrc;
    out.joints = n_;
    bool any_enabled = false;
    for (uint32_t i = 0; i < n_; ++i) {
      const auto& m = c.motor_cmd[motor_[i]];
      const bool on = m.mode != 0;
      any_enabled = any_enabled || on;
      out.position[i] = on ? static_cast<double>(m.q) : 0.0;
      out.velocity[i] = on ? static_cast<double>(m.dq) : 0.0;
      out.effort[i] = on ? static_cast<double>(m.tau) : 0.0;
      out.kp[i] = on ? static_cast<double>(m.kp) : 0.0;
      out.kd[i] = on ? static_cast<double>(m.kd) : 0.0;
    }
    out.mode = any_enabled ? CommandMode::kPosition : CommandMode::kDisabled;
    return Verdict::kOk;
  }

  const void* encodeState(const RobotState& st, const StateMeta& meta, Injection inj) override {
    std::memset(&state_, 0, sizeof(state_));
    if constexpr (Tr::kGo) {
      state_.head[0] = inj == Injection::kBadHeader ? 0 : kGoHead0;
      state_.head[1] = kGoHead1;
      state_.level_flag = kGoLowLevel;
    } else {
      state_.mode_machine = 5;  // an arbitrary robot type id the daemon must echo back
    }
    state_.tick = static_cast<uint32_t>(meta.source_stamp_ns / 1'000'000);
    state_.imu_state.quaternion[0] = 1.0F;
    for (uint32_t i = 0; i < n_; ++i) {
      auto& m = state_.motor_state[motor_[i]];
      m.mode = 1;
      m.q = static_cast<float>(st.position[i]);
      m.dq = static_cast<float>(st.velocity[i]);
      m.tau_est = static_cast<float>(st.effort[i]);
    }
    state_.crc = unitreeCrc(state_);
    if (inj == Injection::kBadCrc) state_.crc ^= 0x00010000U;
    return &state_;
  }

 private:
  uint32_t n_;
  std::vector<uint32_t> motor_;
  uint8_t mode_pr_;
  // Written by the receive thread (decodeState), read by the send thread (encodeCommand).
  std::atomic<uint8_t> mode_machine_{0};
  typename Tr::Cmd cmd_{};      // send thread (daemon) only
  typename Tr::State state_{};  // peer thread only
};

}  // namespace

std::unique_ptr<WireProfile> makeUnitreeProfile(const DdsHalConfig& cfg,
                                                const config::RobotConfig& robot) {
  if (cfg.profile == WireProfileKind::kUnitreeHg) {
    return std::make_unique<UnitreeProfile<HgTraits>>(cfg, robot);
  }
  return std::make_unique<UnitreeProfile<GoTraits>>(cfg, robot);
}

}  // namespace drift::hal
