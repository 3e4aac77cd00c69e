#pragma once
// Simulated CAN motors for the mock bus: MIT-protocol motors and CiA 402 CSP drives that speak
// their protocol frame by frame on one bus endpoint, backed by the simulated robot's joint
// dynamics (hal/sim/joint_dynamics.hpp, same physics as SimRobot), with fault injection.
//
// MIT motor: enters/leaves motor mode on FF..FC / FF..FD, zeroes on FF..FE, runs the PD law of
// the last command at the dynamics rate, answers every frame addressed to it with its state, and
// goes limp when no command arrived for `watchdog_s` (MIT firmware: about 25 ms) until the next
// command (Damiao format replies then carry error 0xD "communication lost").
// CiA 402 drive: boot-up heartbeat, NMT, SDO write of 0x6060 (only CSP = 8 accepted), RPDO1
// latched at SYNC, the DriveStateMachine of cia402.hpp, TPDO1 + TPDO2 after each SYNC while
// operational, heartbeats, EMCY on faults (following error, injected faults, error reset).
//
// Time: service() integrates the dynamics up to clock.nowNs() in fixed substeps, so with a
// ManualClock a test fully controls the simulation; drift-canmotors uses CLOCK_MONOTONIC.
// Faults are scheduled relative to an epoch (setEpoch(); drift-canmotors uses the first command
// frame seen on any bus).
//
// Thread contract: every member from one thread (the motor thread of drift-canmotors or the
// test driver).

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "comms/can/can_socket.hpp"
#include "comms/can/cia402.hpp"
#include "comms/can/clock.hpp"
#include "comms/can/mit_codec.hpp"
#include "comms/can/mock_bus.hpp"
#include "hal/can/can_hal_config.hpp"
#include "hal/sim/joint_dynamics.hpp"

namespace drift::hal {

enum class SimFaultKind : uint8_t {
  kLostReplies = 0,  // motor: replies dropped
  kLateReplies,      // motor: replies delayed by param ms
  kWrongId,          // motor: replies carry an id no motor has
  kMalformed,        // motor: replies truncated to 3 bytes
  kMotorError,       // motor: vendor error code param (MIT) / EMCY param (CiA 402), goes limp
  kSilent,           // motor: stops answering and goes limp
  kErrorWarning,     // bus: controller error-warning frame
  kErrorPassive,     // bus: controller error-passive frame
  kBusOff,           // bus: bus-off for duration_s, then "restarted"
  kBadPosition,      // motor: replies report joint position param (rad) whatever the truth
  kBadVelocity,      // motor: replies report joint velocity param (rad/s)
  kSdoAbort,         // CiA 402 drive: aborts the SDO write of 0x6060 with code param
  kPowerUpFault,     // CiA 402 drive: boots in Fault with error code param (0x603F), at_s unused
  kTemperature,      // MIT motor: replies report param degC
  kFrozenPosition,   // motor: replies repeat the position of the fault's start (stuck encoder)
  kStaysDisabled,    // MIT motor: ignores "enter motor mode" (Damiao status stays 0x0 disabled)
};

struct SimFault {
  SimFaultKind kind = SimFaultKind::kLostReplies;
  std::string target;       // joint name (motor faults) or bus name (bus faults)
  double at_s = 0.0;        // after the epoch
  double duration_s = 0.0;  // 0 = until the end
  double param = 0.0;
  bool started = false;  // bookkeeping of the bank
  bool ended = false;
};

// "kind:target:at_s[:duration_s[:param]]", kind one of lost_replies, late_replies, wrong_id,
// malformed, motor_error, silent, error_warning, error_passive, bus_off, bad_position,
// bad_velocity, sdo_abort, powerup_fault, temperature, frozen_position, stays_disabled.
Result<SimFault> parseSimFault(const std::string& spec);
const char* toString(SimFaultKind k);
bool isBusFault(SimFaultKind k);

struct SimMotorStats {
  uint64_t commands = 0;         // MIT command frames / RPDO1 applied
  uint64_t specials = 0;         // MIT special frames
  uint64_t replies = 0;          // replies / TPDO1 sent
  uint64_t replies_dropped = 0;  // by fault injection
  uint64_t watchdog_trips = 0;
  // ... of them before the first command with kp > 0 (the start-up gap after bring-up; the
  // others happen at the stop, between the last tick and the final frames).
  uint64_t startup_watchdog_trips = 0;
  uint64_t emcy = 0;
};

class SimMotorBank {
 public:
  SimMotorBank(const SimMotorBank&) = delete;
  SimMotorBank& operator=(const SimMotorBank&) = delete;
  SimMotorBank(const config::Config& cfg, const CanHalConfig& can, uint32_t bus,
               std::unique_ptr<comms::can::CanSocket> endpoint, const comms::can::Clock& clock,
               comms::can::MockBus* bus_control);

  void addFault(SimFault f) { faults_.push_back(std::move(f)); }
  void setEpoch(int64_t ns) { epoch_ns_ = ns; }
  int64_t firstCommandNs() const { return first_command_ns_; }
  void setWatchdog(double seconds) { watchdog_ns_ = static_cast<int64_t>(seconds * 1e9); }
  void setFollowingErrorLimit(double rad) { following_error_ = rad; }

  // Reads and answers every queued frame, applies scheduled faults, integrates the dynamics to
  // now, sends heartbeats and due late replies.
  void service();
  int fd() const { return ep_->fd(); }

  // Inspection (same thread).
  bool has(uint32_t joint) const;
  const JointTruth& truth(uint32_t joint) const { return find(joint).truth; }
  bool limp(uint32_t joint) const { return find(joint).limp; }
  bool enabled(uint32_t joint) const { return find(joint).enabled; }
  comms::can::cia402::DriveState driveState(uint32_t joint) const {
    return find(joint).dsm.state();
  }
  comms::can::cia402::NmtState nmtState(uint32_t joint) const { return find(joint).nmt; }
  const SimMotorStats& stats(uint32_t joint) const { return find(joint).stats; }
  void setPosition(uint32_t joint, double q) { find(joint).truth.position = q; }
  // An absolute-encoder offset unknown to the host (what "set zero" at bring-up removes).
  void setEncoderBias(uint32_t joint, double rad) { find(joint).encoder_bias = rad; }

 private:
  struct Sim {
    const CanMotorConfig* cfg = nullptr;
    const config::JointConfig* joint = nullptr;
    JointTruth truth;
    // MIT
    bool enabled = false;
    bool limp = false;
    bool stiff_seen = false;  // a command with kp > 0 arrived (start-up is over)
    comms::can::mit::Command cmd;
    int64_t last_cmd_ns = 0;
    double zero_shift = 0.0;    // raw position at the last "set zero"
    double encoder_bias = 0.0;  // raw = direction * gear * q + zero_offset + encoder_bias
    uint8_t error = 0;
    bool frozen = false;  // kFrozenPosition: the repeated position (motor side / counts)
    double frozen_p = 0.0;
    // CiA 402
    uint16_t error_code = 0;  // 0x603F
    comms::can::cia402::NmtState nmt = comms::can::cia402::NmtState::kBootUp;
    comms::can::cia402::DriveStateMachine dsm;
    bool booted = false;
    uint8_t mode = 0;
    bool rpdo_pending = false;
    comms::can::cia402::Rpdo1 rpdo;
    double target = 0.0, target_velocity = 0.0;  // joint side
    bool was_enabled = false;
    int64_t next_heartbeat_ns = 0;
    int64_t last_sync_ns = 0;
    SimMotorStats stats;
  };
  struct Delayed {
    int64_t due_ns;
    comms::can::Frame frame;
  };

  Sim& find(uint32_t joint);
  const Sim& find(uint32_t joint) const;
  bool faultActive(SimFaultKind k, const Sim& s, int64_t now, double* param = nullptr) const;
  void applyBusFaults(int64_t now);
  void advance(int64_t now);
  double torque(const Sim& s) const;
  void handleFrame(const comms::can::Frame& f, int64_t now);
  void handleMit(Sim& s, const comms::can::Frame& f, int64_t now);
  void handleCia(Sim& s, const comms::can::Frame& f, int64_t now);
  void onSync(Sim& s, int64_t now);
  void reply(Sim& s, comms::can::Frame f, int64_t now);
  void sendMitState(Sim& s, int64_t now);
  void send(const comms::can::Frame& f);
  double motorPosition(const Sim& s) const;
  uint32_t unusedId(const Sim& s) const;

  config::Config cfg_;  // own copies: sims_ point into them (the bank is not movable)
  CanHalConfig can_;
  std::unique_ptr<comms::can::CanSocket> ep_;
  const comms::can::Clock& clock_;
  comms::can::MockBus* bus_;
  std::string bus_name_;
  std::vector<Sim> sims_;
  std::vector<SimFault> faults_;
  std::deque<Delayed> delayed_;
  int64_t sim_ns_ = -1;
  int64_t step_ns_ = 0;
  int64_t epoch_ns_ = -1;
  int64_t first_command_ns_ = -1;
  int64_t watchdog_ns_ = 25'000'000;
  double following_error_ = 1.0;  // rad, joint side
};

}  // namespace drift::hal
