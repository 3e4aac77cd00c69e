#pragma once
// DdsPeer: a test robot that speaks one of DdsHal's wire profiles (the robot side): it
// subscribes to commands, integrates the SimRobot joint dynamics one motor tick per period
// (or, in echo mode, one tick per received command), and publishes its state.
//
// For tests it can misbehave on purpose: stop and resume publishing, publish malformed states
// (bad CRC, bad header, wrong size), NaN positions, jumps of its source clock, and run a second
// writer on the command topic. It locks on to the first command writer it hears and drops (and
// counts) commands from any other writer, as a robot should.
//
// Thread contract: create() and run() on one thread; setPublishing(), setInjection(),
// counters() and truth() from any thread.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "comms/dds/participant.hpp"
#include "config/config.hpp"
#include "hal/dds/dds_hal_config.hpp"
#include "hal/dds/wire_profile.hpp"
#include "hal/sim/sim_robot.hpp"

namespace drift::hal {

enum class PeerFault : uint8_t {
  kNone,
  kBadCrc,
  kBadHeader,
  kWrongSize,
  kNan,  // NaN position
  kClockJump,
  kBadPosition,  // position 10 rad beyond the joint's upper limit
  kBadVelocity,  // velocity 10 x the joint's velocity limit
  kJump,         // position offset by +1 rad from the first injected sample on
  kNanVelocity,
  kNanEffort,  // like joint_state_broadcaster on a robot without effort sensing
};
Result<PeerFault> parsePeerFault(const std::string& s);

struct PeerOptions {
  bool echo = false;          // publish a state right after each command (benchmark)
  bool reverse_names = true;  // ros2_control: publish JointState names in reverse order
  PeerFault fault = PeerFault::kNone;
  uint32_t fault_every = 1;        // inject into every N-th published state
  double clock_jump_s = 10.0;      // size of each injected source clock jump
  bool second_publisher = false;   // once locked on, also write commands from a second writer
  uint32_t native_fault_bits = 0;  // drift_native: fault word published in every state
  uint32_t fault_joint = 0;        // robot joint (config order) the value faults go into
  double fault_after_s = 0.0;      // inject only from this long after the first command on
  double fault_for_s = 0.0;        // ... and for this long (0 = until the end), then plausible
  std::vector<std::string> extra_joints;  // ros2_control: joints published beyond the robot's
  std::vector<std::string> drop_joints;   // ros2_control: robot joints left out of the state
  uint32_t record_commands = 0;           // remember how far the first N commands are from the pose
};

struct PeerCounters {
  uint64_t commands = 0;          // accepted commands
  uint64_t foreign_commands = 0;  // from a writer other than the one locked on to
  uint64_t bad_commands = 0;      // CRC, header, size or NaN
  uint64_t states_published = 0;
  uint64_t injected = 0;
  uint64_t second_publisher_writes = 0;
  // The first `record_commands` position commands: the largest |command - measured position|
  // over their joints (the pose when each command arrived), and how many were recorded.
  uint64_t recorded_commands = 0;
  double first_commands_max_offset = 0.0;
  // With fault_for_s: the position commands received after the fault ended, and their largest
  // |command - measured position| (a reset must resume from where the robot is).
  uint64_t after_fault_commands = 0;
  double after_fault_max_offset = 0.0;
};

class DdsPeer {
 public:
  static Result<std::unique_ptr<DdsPeer>> create(const config::Config& cfg, const PeerOptions& opt);
  ~DdsPeer();
  DdsPeer(const DdsPeer&) = delete;
  DdsPeer& operator=(const DdsPeer&) = delete;

  // Runs until `stop` becomes true.
  void run(const std::atomic<bool>& stop);

  void setPublishing(bool on) { publishing_.store(on, std::memory_order_relaxed); }
  void setFault(PeerFault f, uint32_t every);
  PeerCounters counters() const;
  RobotState truth() const;
  double motorHz() const { return motor_hz_; }

 private:
  DdsPeer() = default;
  void takeCommands();
  void step();
  void publishState();

  DdsHalConfig dds_;
  config::RobotConfig robot_;
  PeerOptions opt_;
  double motor_hz_ = 0.0;
  uint32_t n_ = 0;
  std::unique_ptr<SimRobot> sim_;
  std::unique_ptr<WireProfile> profile_;
  std::unique_ptr<comms::dds::Participant> participant_;
  comms::dds::Entity command_topic_, state_topic_, cmd_reader_, state_writer_, second_writer_;
  comms::dds::Entity waitset_, read_cond_;
  std::vector<uint64_t> rx_buf_;
  std::unique_ptr<WireProfile> second_profile_;

  // Loop-thread state.
  dds_instance_handle_t locked_writer_ = 0;
  Command cmd_{};
  CommandMeta cmd_meta_{};
  uint64_t state_seq_ = 0;
  int64_t clock_offset_ns_ = 0;
  uint64_t publish_count_ = 0;
  int64_t first_command_ns_ = 0;
  bool faultEnded() const;  // fault_for_s has passed since the fault started
  // Echo mode: the listener and the idle publisher of run() take turns (loop state above).
  std::mutex echo_mu_;
  bool echo_ready_ = false;  // set by run(): the listener answers only while run() runs
  uint64_t idle_commands_ = 0;
  bool jumped_ = false;

  // relaxed: stand-alone switches set by a controlling thread, read by the loop.
  std::atomic<bool> publishing_{true};
  std::atomic<uint8_t> fault_{0};         // relaxed: stand-alone switch
  std::atomic<uint32_t> fault_every_{1};  // relaxed: stand-alone switch
  mutable std::mutex mutex_;  // guards counters_ and truth_ for readers on other threads
  PeerCounters counters_;
  RobotState truth_{};
};

}  // namespace drift::hal
