#pragma once
// CanHal: robot joints driven by motors on one or more CAN buses (MIT-protocol motors and
// CiA 402 drives in cyclic synchronous position), behind the RobotHal contract.
//
// Per tick the executor calls read() then write():
//   read()   drains every bus without blocking (bounded), decodes replies / TPDOs / EMCY /
//            heartbeats / error frames, checks each motor's reply timeout, fills the state;
//   write()  sends exactly one command frame per motor (MIT command or CiA 402 RPDO1) plus one
//            SYNC per bus that carries CiA 402 drives.
// Any motor fault (timeout, malformed reply, vendor error code, EMCY, drive fault, bus-off,
// error-passive, a non-finite command) latches the HAL fault: read() returns kFault from then on
// and write() sends every motor the configured safe state (hal.can.fault_state: damp = zero
// stiffness with damp_kd / CiA quick stop, disable = exit motor mode / CiA shutdown) whatever
// the executor asks. Each fault is logged once, naming the motor and the cause, by a non-RT
// logger thread fed from an SPSC event ring (the RT path never formats or writes text).
// hal.can.bus_off_recovery: restart re-enables the motors of a bus after the controller reports
// "restarted" (restart-ms) and clears their bus-off fault; latch keeps it until deactivate().
//
// Joint <-> motor mapping: motor = direction * gear_ratio * joint + zero_offset (rad, motor
// side); velocity likewise without the offset; torque_motor = direction * torque_joint /
// gear_ratio; kp_motor = kp_joint / gear_ratio^2 (same for kd).
//
// Thread contract: configure()/activate()/deactivate() and the setters from the owner (non-RT)
// thread; read()/write() from the executor thread only, between activate() and deactivate();
// counters() from any thread (relaxed atomics, see can_counters.hpp). From the end of activate()
// to the first write() a keep-alive thread owns the buses (can_hal_keepalive.cpp); read() then
// reports the bring-up state without touching them.

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "comms/can/can_socket.hpp"
#include "comms/can/cia402.hpp"
#include "comms/can/clock.hpp"
#include "comms/can/frame_log.hpp"
#include "hal/can/can_counters.hpp"
#include "hal/can/can_events.hpp"
#include "hal/can/can_hal_config.hpp"
#include "hal/robot_hal.hpp"

namespace drift::hal {

class CanHal final : public RobotHal {
 public:
  CanHal(const config::Config& cfg, CanHalConfig can,
         const comms::can::Clock& clock = comms::can::monotonicClock());
  ~CanHal() override;

  std::string name() const override { return "can"; }
  HalCapabilities capabilities() const override;

  Result<void> configure() override;   // opens the buses, builds the routing tables
  Result<void> activate() override;    // bring-up: enable, zero if asked, wait for replies
  Result<void> deactivate() override;  // shutdown: safe state, disable, stop the logger

  HalStatus read(RobotState& state) noexcept override;    // RT-safe
  HalStatus write(const Command& cmd) noexcept override;  // RT-safe

  // Re-runs the bring-up of the faulted motors from the RT path (can_hal_recovery.cpp).
  bool requestRecovery() override;
  RecoveryStatus recoveryStatus(std::string* reason) override;
  void clearFaultFromRT() noexcept override;  // RT-safe

  const CanHalCounters& counters() const { return counters_; }
  // Every field of counters() as "can.<bus>.<field>" / "can.<joint>.<field>" (hal_counters.hpp).
  void describeCounters(HalCounterList& out) const override;
  const CanHalConfig& canConfig() const { return can_; }

  // Called instead of sleeping while bring-up/shutdown wait for the bus (tests use it to pump
  // an in-process mock bus, step the simulated motors and advance a manual clock).
  void setIdleHook(std::function<void()> idle) { idle_ = std::move(idle); }
  // Receives every log line (default: stderr). Set before activate(). Called from the logger
  // thread and the owner thread, never concurrently (serialised by log_mu_).
  void setLogSink(std::function<void(const std::string&)> sink) { sink_ = std::move(sink); }
  // Formats and emits the queued events now (also done by the logger thread every 10 ms).
  void flushLog();
  // One line per bus and one per motor with a non-zero fault/error counter (non-RT); also
  // logged by deactivate() so that a driftd log shows what happened on the buses.
  std::vector<std::string> counterSummary() const;

 private:
  enum class RouteKind : uint8_t { kNone = 0, kMitReply, kTpdo1, kTpdo2, kEmcy, kHeartbeat, kSdo };
  struct Route {
    int16_t motor = -1;  // -1: MIT reply id shared by several motors (match the payload id)
    RouteKind kind = RouteKind::kNone;
  };
  enum class BringUp : uint8_t {
    kStart = 0,
    kEntered,
    kZeroed,
    kSdo,
    kStarted,
    kEnabling,
    kFaultAtStart,  // CiA 402: reported Fault at bring-up; reading 0x603F before refusing
    kDone
  };
  // What a motor is sent while the HAL fault is latched (docs/safety.md "Fault reactions").
  enum class Reaction : uint8_t { kNone = 0, kQuickStop, kHold, kDamp, kDisabled };
  struct Motor {
    const CanMotorConfig* cfg = nullptr;
    const config::JointConfig* joint = nullptr;
    uint16_t index = 0;  // joint index
    double q = 0.0, qd = 0.0, tau = 0.0;
    int64_t last_reply_ns = 0;
    int64_t last_heartbeat_ns = 0;
    bool replied = false;  // reply since the last write()
    bool faulted = false;
    bool reenable = false;  // MIT: send "enter motor mode" on the next write (bus restart)
    CanFaultCause cause = CanFaultCause::kNone;
    BringUp stage = BringUp::kStart;
    comms::can::cia402::DriveState drive = comms::can::cia402::DriveState::kNotReadyToSwitchOn;
    comms::can::cia402::NmtState nmt = comms::can::cia402::NmtState::kBootUp;
    uint16_t last_cw = 0;
    bool have_position = false;
    int32_t position_counts = 0;
    // Last plausible position sample (the jump check), and the refused value (bring-up message).
    bool sampled = false;
    double sample_q = 0.0;
    int64_t sample_ns = 0;
    double bad_value = 0.0;
    // Joint-side velocity bound of the plausibility check: MIT, the model's range (a reply at
    // the top code of the range is saturated: the true speed is unknown); CiA 402,
    // feedback.velocity_factor * velocity_max.
    double v_limit = 0.0;
    uint32_t sdo_abort = 0;   // CiA 402: abort code of the last refused SDO write (bring-up)
    uint32_t error_603f = 0;  // CiA 402: 0x603F read at bring-up (drive in fault)
    bool have_603f = false;
    uint16_t statusword = 0;  // CiA 402: last TPDO1 statusword
    uint8_t mit_status = 0;   // MIT: error/status nibble of the last reply
    bool temp_warned = false;
    // Fault reaction.
    Reaction react = Reaction::kNone;
    int64_t react_ns = 0;
    double hold_q = 0.0;
    // Recovery (driftctl reset): re-running bring-up tick by tick.
    bool recovering = false;
    bool rec_round = false;      // part of the last recovery attempt
    int64_t next_resend_ns = 0;  // CiA 402 NMT start while recovering
    CanFaultCause prev_cause = CanFaultCause::kNone;
    // Stuck encoder: the raw position code and when it last changed, and the commanded target
    // then and now.
    double raw_pos = 0.0;
    int64_t raw_since_ns = 0;
    bool raw_valid = false;
    double cmd_at_change = 0.0;
    double last_target = 0.0;
    bool target_valid = false;
  };
  struct Bus {
    const CanBusConfig* cfg = nullptr;
    std::unique_ptr<comms::can::CanSocket> sock;
    std::vector<Route> routes;     // indexed by the 11-bit CAN id
    std::vector<uint16_t> motors;  // indices into motors_
    bool has_cia = false;
    comms::can::BusState state = comms::can::BusState::kErrorActive;
    uint16_t log_iface = 0;
    uint32_t rx_budget = 0;  // max frames drained per read()
  };

  // RT-safe helpers (can_hal_rt.cpp).
  void handleFrame(Bus& bus, uint8_t bus_index, const comms::can::Frame& f, int64_t now) noexcept;
  void handleMitReply(Bus& bus, uint8_t bi, const comms::can::Frame& f, int64_t now) noexcept;
  void handleErrorFrame(Bus& bus, uint8_t bi, const comms::can::Frame& f, int64_t now) noexcept;
  void latchFault(Motor& m, CanFaultCause cause, uint32_t detail, int64_t now) noexcept;
  void malformedEvent(uint8_t bi, uint16_t motor, const comms::can::Frame& f, uint64_t n,
                      int64_t now) noexcept;
  static bool feedbackRefused(const Motor& m) noexcept {
    return m.faulted && m.cause >= CanFaultCause::kFeedbackPosition;
  }
  bool plausiblePosition(Motor& m, double q, int64_t now) noexcept;
  bool plausibleVelocity(Motor& m, double qd, int64_t now) noexcept;
  void refuseFeedback(Motor& m, CanFaultCause cause, double value, int64_t now) noexcept;
  void sendFrame(Bus& bus, uint8_t bi, const comms::can::Frame& f, int64_t now) noexcept;
  void sendMit(Bus& bus, uint8_t bi, Motor& m, const Command& cmd, int64_t now) noexcept;
  void sendCia(Bus& bus, uint8_t bi, Motor& m, const Command& cmd, int64_t now) noexcept;
  void drainBus(Bus& bus, uint8_t bi, int64_t now, uint32_t budget) noexcept;
  void advanceReaction(Motor& m, int64_t now) noexcept;
  double limitStep(Motor& m, double target) noexcept;
  void noteRawPosition(Motor& m, double raw, int64_t now) noexcept;
  void checkStuck(Motor& m, double target, bool stiff, int64_t now) noexcept;
  void checkTemperature(Motor& m, int temp, int64_t now) noexcept;
  void startRecoveryFromRT(int64_t now) noexcept;
  void stepRecoveryFromRT(int64_t now) noexcept;
  void sendRecovery(Bus& bus, uint8_t bi, Motor& m, int64_t now) noexcept;
  void event(CanEventKind kind, uint8_t bus, uint16_t motor, uint32_t a, uint32_t b,
             int64_t now) noexcept;

  // Non-RT (can_hal.cpp).
  std::string describeMotor(const Motor& m) const;
  std::string formatEvent(const CanEvent& e) const;
  std::string describeFeedback(const Motor& m, CanFaultCause cause, double value) const;
  void emit(const std::string& line) const;
  void idle() const;
  Result<void> bringUp();
  std::string powerUpFault(const Motor& m) const;  // "motor 'x' (...) powered up in fault: ..."

  void sendSafeState(int64_t now, bool final_disable);
  void loggerLoop();

  // Keep-alive from the end of bring-up to the first write() (can_hal_keepalive.cpp).
  void startKeepAlive();  // owner thread, end of activate()
  void stopKeepAlive();   // owner thread: deactivate(), destructor
  void keepAliveLoop();
  bool takeBusesFromKeepAlive() noexcept;  // RT-safe; false: try again next tick

  config::Config cfg_;
  CanHalConfig can_;
  const comms::can::Clock& clock_;
  std::vector<Motor> motors_;
  std::vector<Bus> buses_;
  CanHalCounters counters_;
  CanEventRing events_{kCanEventRingCapacity};
  mutable std::mutex log_mu_;  // serialises the two consumers of events_ (logger, flushLog)
  std::unique_ptr<comms::can::FrameLog> frame_log_;
  std::function<void()> idle_;
  std::function<void(const std::string&)> sink_;
  bool configured_ = false;
  bool active_ = false;         // owner thread; read()/write() only run while set
  bool fault_latched_ = false;  // RT thread (mirrored into counters_.fault_latched)
  // Set by activate(), cleared by the first write(): the reply timeouts count from the first
  // command, not from the end of bring-up (the executor's start-up gap is no motor's fault).
  bool first_write_pending_ = false;
  // False while the keep-alive thread owns the buses (activate() to the first write() that took
  // them); owner thread, then the RT thread (the executor orders the two).
  bool rt_has_buses_ = true;
  int64_t tick_ns_ = 0;
  // Recovery handshake. recovery_req_: owner -> RT (release store / acq_rel exchange: the RT
  // thread sees the request after the owner set recovery_state_ to kRunning).
  // recovery_state_: RT -> owner (release store after recovery_motor_/cause_/detail_, acquire
  // load by recoveryStatus(), which then reads those three relaxed).
  std::atomic<uint8_t> recovery_req_{0};
  std::atomic<uint8_t> recovery_state_{0};
  std::atomic<uint32_t> recovery_motor_{0};
  std::atomic<uint32_t> recovery_cause_{0};
  std::atomic<uint32_t> recovery_detail_{0};
  int64_t recovery_start_ns_ = 0;  // RT thread
  // Keep-alive hand-off. bus_owner_ says who may touch the buses (sockets, frame log, tx
  // counters): kBusFree / kBusKeepAlive (the keep-alive thread inside one round of sends) /
  // kBusRt (the RT thread, for good). The keep-alive thread enters a round with an acquire CAS
  // free -> keep-alive and leaves it with a release store; the RT thread's acquire CAS free ->
  // rt therefore sees every effect of the last round, and no round starts after it.
  static constexpr uint8_t kBusFree = 0, kBusKeepAlive = 1, kBusRt = 2;
  std::atomic<uint8_t> bus_owner_{kBusRt};
  // relaxed: stop request of the owner thread; join() orders everything else.
  std::atomic<bool> keepalive_stop_{false};
  struct KeepAliveFrame {
    uint8_t bus = 0;
    comms::can::Frame frame;
  };
  std::vector<KeepAliveFrame> keepalive_frames_;  // built by activate(), read-only afterwards
  std::thread keepalive_;
  // relaxed: stop flag of the logger thread; join() orders everything else.
  std::atomic<bool> logger_running_{false};
  std::thread logger_;
};

}  // namespace drift::hal

namespace drift::hal {
// Builds the HAL from the parsed hal.can (used by makeHal for hal.type: can).
Result<std::unique_ptr<RobotHal>> makeCanHal(const config::Config& cfg);
}  // namespace drift::hal
