#pragma once
// `hal.can`: buses, motors and motor models of the CAN HAL (docs/can.md). Parsed by
// config::loadConfig() with the robot and rates of the same file, and validated there: the joint
// limits against the motor model's ranges, unique ids per bus, and the frames the motor rate puts
// on each bus against its bitrate. config/can-mit.yaml and config/can-cia402.yaml are examples.
//
// The MIT motor-model table and its Range type live here, not in comms/can: model names and their
// ranges are configuration (hal.can.models overrides and extends them), and the limits check that
// needs them runs in --check-config. comms/can/mit_codec.hpp uses the same type by alias.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace drift::config {

inline constexpr uint32_t kMaxCanBuses = 8;

enum class MitReplyFormat : uint8_t { kCheetah6 = 0, kCubeMars8, kDamiao8 };

// Ranges of one MIT motor model (physical units at the motor's output: rad, rad/s, Nm).
struct MitRange {
  double p_min = -12.5, p_max = 12.5;
  double v_min = -50.0, v_max = 50.0;
  double kp_min = 0.0, kp_max = 500.0;
  double kd_min = 0.0, kd_max = 5.0;
  double t_min = -18.0, t_max = 18.0;
  MitReplyFormat reply = MitReplyFormat::kCheetah6;
  // Temperature thresholds (degC) of replies that carry one (cubemars8, damiao8): warn logs once
  // per crossing, fault latches (docs/can.md "Temperature").
  double temp_warn_c = 80.0;
  double temp_fault_c = 100.0;
};

// Bytes of a reply frame of `fmt` (cheetah6: 6, the others 8).
uint8_t mitReplyBytes(MitReplyFormat fmt) noexcept;

// The built-in motor models ("ak80-9", "dm4310", ...), overridable by hal.can.models.
const std::vector<std::pair<std::string, MitRange>>& builtinMitModels();

enum class CanProtocol : uint8_t { kMit = 0, kCia402 };
// The reaction of the healthy motors to a latched HAL fault (docs/safety.md "Fault reactions");
// a faulted motor always gets the damp state (its feedback may be untrusted).
enum class CanFaultState : uint8_t { kDamp = 0, kDisable, kHold, kQuickStopThenHold };
enum class BusOffRecovery : uint8_t { kLatch = 0, kRestart };
const char* toString(CanProtocol p);
const char* toString(CanFaultState s);

struct CanBusConfig {
  std::string name;       // used in log lines and the frame log ("bus0")
  std::string interface;  // "can0" (SocketCAN) or "mock:/path/to/bus.sock" (mock bus broker)
  uint32_t bitrate = 1'000'000;
  bool fd = false;        // open with CAN_RAW_FD_FRAMES
  double max_load = 0.8;  // fraction of the bitrate the cyclic traffic may use
};

struct CanMotorConfig {
  std::string joint;
  uint32_t joint_index = 0;
  uint32_t bus = 0;  // index into CanHalConfig::buses
  CanProtocol protocol = CanProtocol::kMit;
  uint32_t id = 0;        // MIT motor id (1..0x7FF; Damiao 1..15) / CANopen node id (1..127)
  uint32_t reply_id = 0;  // MIT: CAN id the motor answers on (the "master id")
  std::string model;
  MitRange range;                    // MIT: ranges of the model
  int direction = 1;                 // +1 / -1
  double zero_offset = 0.0;          // motor position (rad, motor side) at joint position 0
  double gear_ratio = 1.0;           // motor rad per joint rad
  bool zero_on_start = false;        // MIT: send "set zero" at bring-up
  double counts_per_rad = 0.0;       // CiA 402: drive position counts per motor rad
  double heartbeat_timeout_s = 0.0;  // CiA 402: 0 = heartbeat not monitored
  double reply_timeout_s = 0.0;      // per motor; from hal.can.reply_timeout_ms unless set
};

// `hal.can.feedback`: what a plausible reply is (docs/safety.md). A reply outside these bounds
// latches a fault (and refuses activation at bring-up) before any stiff command goes out.
struct FeedbackLimits {
  double position_margin = 0.2;  // rad, joint side, allowed beyond [position_min, position_max]
  double velocity_factor = 3.0;  // CiA 402: |velocity| may reach this * joint velocity_max
};

// `hal.can.quick_stop`: a CiA 402 quick stop is held until the drive reports a standstill
// (statusword bit 10 "target reached" in quick stop active, or |velocity| below
// standstill_velocity) or timeout_s passed; only then the configured state follows.
struct QuickStopConfig {
  double standstill_velocity = 0.02;  // rad/s, joint side
  double timeout_s = 2.0;
};

// `hal.can.stuck_encoder`: a motor whose position replies stay bit-identical while the commanded
// position moved by more than `motion` rad over at least `time_s` latches a fault.
struct StuckEncoderConfig {
  double motion = 0.2;  // rad, joint side, 0 = off
  double time_s = 0.1;
};

struct CanHalConfig {
  std::vector<CanBusConfig> buses;
  std::vector<CanMotorConfig> motors;  // one per robot joint, in the file's order
  double motor_hz = 500.0;
  double bringup_timeout_s = 1.0;
  CanFaultState fault_state = CanFaultState::kDamp;
  double damp_kd = 1.0;  // joint-side damping gain of the safe state, Nm s/rad
  BusOffRecovery bus_off_recovery = BusOffRecovery::kLatch;
  bool error_passive_is_fault = true;
  std::string frame_log;  // candump-format log path, absolute ("" = off)
  FeedbackLimits feedback;
  QuickStopConfig quick_stop;
  StuckEncoderConfig stuck_encoder;
  // CiA 402: a drive that reports Fault at bring-up is refused (naming 0x603F) unless set.
  bool fault_reset_on_start = false;
  // No command with kp > 0 (MIT) / no CSP target (CiA 402) farther than this from the measured
  // position (rad, joint side); clamped and counted as step_clamped. Reset recovery holds there.
  double max_position_step = 0.5;
  // From the end of bring-up to the executor's first write(), a keep-alive thread re-sends
  // every motor's zero-stiffness frame this often (s; 0 = off), so that no motor firmware
  // watchdog expires in the start-up gap. From hal.can.keepalive_ms (default: one motor period).
  double keepalive_s = 0.002;
};

// Frame size on the wire in bits, worst-case bit stuffing, standard (11-bit) id, classic CAN.
uint32_t classicFrameBits(uint8_t payload_bytes);

struct BusLoad {
  double frames_per_s = 0.0;
  double bits_per_s = 0.0;
  double load = 0.0;  // bits_per_s / bitrate
};
// Cyclic traffic per bus for the configured rate: MIT command + reply per motor per tick;
// CiA 402 RPDO1 + TPDO1 + TPDO2 per drive per tick, one SYNC per bus per tick, heartbeats.
std::vector<BusLoad> computeBusLoad(const CanHalConfig& c);

}  // namespace drift::config
