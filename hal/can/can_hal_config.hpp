#pragma once
// Configuration of the CAN HAL (`hal.can` in the driftd YAML), parsed strictly (unknown keys
// and every range error name the key path and file:line:col) and validated against the bus
// capacity: the frames the chosen motor rate puts on each bus must fit its bitrate.
// See docs/can.md for every key and config/can-mit.yaml, config/can-cia402.yaml for examples.

#include <cstdint>
#include <string>
#include <vector>

#include "comms/can/mit_codec.hpp"
#include "config/config.hpp"

namespace drift::hal {

inline constexpr uint32_t kMaxCanBuses = 8;

enum class CanProtocol : uint8_t { kMit = 0, kCia402 };
enum class CanFaultState : uint8_t { kDamp = 0, kDisable };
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
  comms::can::mit::Range range;      // MIT: ranges of the model
  int direction = 1;                 // +1 / -1
  double zero_offset = 0.0;          // motor position (rad, motor side) at joint position 0
  double gear_ratio = 1.0;           // motor rad per joint rad
  bool zero_on_start = false;        // MIT: send "set zero" at bring-up
  double counts_per_rad = 0.0;       // CiA 402: drive position counts per motor rad
  double heartbeat_timeout_s = 0.0;  // CiA 402: 0 = heartbeat not monitored
  double reply_timeout_s = 0.0;      // per motor; from hal.can.reply_timeout_ms unless set
};

struct CanHalConfig {
  std::vector<CanBusConfig> buses;
  std::vector<CanMotorConfig> motors;  // one per robot joint, any order
  double motor_hz = 500.0;
  double bringup_timeout_s = 1.0;
  CanFaultState fault_state = CanFaultState::kDamp;
  double damp_kd = 1.0;  // joint-side damping gain of the safe state, Nm s/rad
  BusOffRecovery bus_off_recovery = BusOffRecovery::kLatch;
  bool error_passive_is_fault = true;
  std::string frame_log;  // candump-format log path ("" = off)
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

// Parses cfg.hal.can for the robot and rates of `cfg` and validates the layout.
Result<CanHalConfig> parseCanHalConfig(const config::Config& cfg);

// The built-in motor models ("ak80-9", "dm4310", ...), overridable by hal.can.models.
const std::vector<std::pair<std::string, comms::can::mit::Range>>& builtinMitModels();

}  // namespace drift::hal
