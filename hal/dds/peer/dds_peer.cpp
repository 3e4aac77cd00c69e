#include "hal/dds/peer/dds_peer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include "base/clock.hpp"

namespace drift::hal {

namespace {

bool finiteCommand(const Command& c) {
  for (uint32_t i = 0; i < c.joints; ++i) {
    if (!std::isfinite(c.position[i]) || !std::isfinite(c.velocity[i]) ||
        !std::isfinite(c.effort[i]) || !std::isfinite(c.kp[i]) || !std::isfinite(c.kd[i])) {
      return false;
    }
  }
  return true;
}

}  // namespace

Result<PeerFault> parsePeerFault(const std::string& s) {
  if (s == "none") return PeerFault::kNone;
  if (s == "bad-crc") return PeerFault::kBadCrc;
  if (s == "bad-header") return PeerFault::kBadHeader;
  if (s == "wrong-size") return PeerFault::kWrongSize;
  if (s == "nan") return PeerFault::kNan;
  if (s == "clock-jump") return PeerFault::kClockJump;
  if (s == "bad-position") return PeerFault::kBadPosition;
  if (s == "bad-velocity") return PeerFault::kBadVelocity;
  if (s == "jump") return PeerFault::kJump;
  if (s == "nan-velocity") return PeerFault::kNanVelocity;
  if (s == "nan-effort") return PeerFault::kNanEffort;
  return makeError("unknown fault '" + s +
                   "' (none, bad-crc, bad-header, wrong-size, nan, clock-jump, bad-position, "
                   "bad-velocity, jump, nan-velocity, nan-effort)");
}

Result<std::unique_ptr<DdsPeer>> DdsPeer::create(const config::Config& cfg,
                                                 const PeerOptions& opt) {
  const auto& dds = cfg.hal.dds;
  if (!dds) return makeError(cfg.file + ": the DDS peer needs a hal.dds section");
  std::unique_ptr<DdsPeer> p(new DdsPeer());
  p->dds_ = *dds;
  p->robot_ = cfg.robot;
  p->opt_ = opt;
  p->motor_hz_ = cfg.rates.motorHz();
  p->n_ = static_cast<uint32_t>(cfg.robot.joints.size());
  p->sim_ = std::make_unique<SimRobot>(cfg.robot, cfg.hal.sim, p->motor_hz_);
  if (auto r = p->sim_->configure(); !r) return makeError("peer: " + r.error());
  if (auto r = p->sim_->activate(); !r) return makeError("peer: " + r.error());
  if (opt.fault_joint >= p->n_) return makeError("peer: --fault-joint is not a robot joint");
  std::vector<std::string> wire;
  if (p->dds_.profile == WireProfileKind::kRos2Control) {
    for (const auto& j : cfg.robot.joints)
      wire.push_back(j.name);
    if (opt.reverse_names) std::reverse(wire.begin(), wire.end());
    for (const auto& d : opt.drop_joints)
      wire.erase(std::remove(wire.begin(), wire.end(), d), wire.end());
    // Extra joints go first, as a broadcaster listing a gripper before the arm would.
    wire.insert(wire.begin(), opt.extra_joints.begin(), opt.extra_joints.end());
  } else if (!opt.extra_joints.empty() || !opt.drop_joints.empty()) {
    return makeError("peer: --extra-joint and --drop-joint need the ros2_control profile");
  }
  p->profile_ = makeWireProfile(p->dds_, cfg.robot, wire);
  p->setFault(opt.fault, opt.fault_every);
  auto part = comms::dds::Participant::create(p->dds_.participant);
  if (!part) return makeError("peer: " + part.error());
  p->participant_ = std::move(part.value());
  auto ct = p->participant_->topic(p->profile_->commandType(), p->dds_.command_topic);
  if (!ct) return makeError("peer: " + ct.error());
  p->command_topic_ = std::move(ct.value());
  auto st = p->participant_->topic(p->profile_->stateType(), p->dds_.state_topic);
  if (!st) return makeError("peer: " + st.error());
  p->state_topic_ = std::move(st.value());
  // The robot side subscribes best-effort (matches best-effort and reliable command writers).
  // Echo mode answers in a data-available listener, on the Cyclone thread that received the
  // command (as `ddsperf pong` does): the round trip has no thread hop of the peer's own.
  dds_listener_t* l = nullptr;
  if (opt.echo) {
    l = dds_create_listener(p.get());
    dds_lset_data_available(l, [](dds_entity_t, void* arg) {
      auto* self = static_cast<DdsPeer*>(arg);
      std::lock_guard lock(self->echo_mu_);
      if (!self->echo_ready_) return;
      const uint64_t before = self->counters().commands;
      self->takeCommands();
      if (self->counters().commands == before) return;
      self->step();
      self->publishState();
    });
  }
  auto r = p->participant_->reader(p->command_topic_,
                                   comms::dds::defaultQos(comms::dds::QosProfile::kCommand), l);
  if (l != nullptr) dds_delete_listener(l);
  if (!r) return makeError("peer: " + r.error());
  p->cmd_reader_ = std::move(r.value());
  auto w = p->participant_->writer(p->state_topic_, p->dds_.state_qos);
  if (!w) return makeError("peer: " + w.error());
  p->state_writer_ = std::move(w.value());
  if (opt.second_publisher) p->second_profile_ = makeWireProfile(p->dds_, cfg.robot);
  const dds_entity_t ws = dds_create_waitset(p->participant_->get());
  if (ws < 0) return comms::dds::ddsError("peer: dds_create_waitset", ws);
  p->waitset_ = comms::dds::Entity(ws);
  const dds_entity_t rc = dds_create_readcondition(p->cmd_reader_.get(), DDS_ANY_STATE);
  if (rc < 0) return comms::dds::ddsError("peer: dds_create_readcondition", rc);
  p->read_cond_ = comms::dds::Entity(rc);
  dds_waitset_attach(ws, rc, 0);
  const size_t words = (p->profile_->commandType()->m_size + 7) / 8;
  p->rx_buf_.assign(words, 0);
  p->cmd_ = Command{};
  p->cmd_.joints = p->n_;
  p->cmd_.mode = CommandMode::kDisabled;
  p->truth_ = p->sim_->trueState();
  return p;
}

DdsPeer::~DdsPeer() {
  if (dds_.profile == WireProfileKind::kRos2Control && !rx_buf_.empty()) {
    dds_sample_free(rx_buf_.data(), profile_->commandType(), DDS_FREE_CONTENTS);
  }
}

void DdsPeer::setFault(PeerFault f, uint32_t every) {
  fault_every_.store(every == 0 ? 1 : every, std::memory_order_relaxed);  // relaxed: switch
  fault_.store(static_cast<uint8_t>(f), std::memory_order_relaxed);       // relaxed: switch
}

PeerCounters DdsPeer::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

RobotState DdsPeer::truth() const {
  std::lock_guard lock(mutex_);
  return truth_;
}

void DdsPeer::takeCommands() {
  const bool flat = dds_.profile != WireProfileKind::kRos2Control;
  for (;;) {
    if (flat) std::memset(rx_buf_.data(), 0, rx_buf_.size() * sizeof(uint64_t));
    void* samples[1] = {rx_buf_.data()};
    dds_sample_info_t info{};
    if (dds_take(cmd_reader_.get(), samples, &info, 1, 1) <= 0) return;
    if (!info.valid_data) continue;
    std::lock_guard lock(mutex_);
    if (locked_writer_ == 0) locked_writer_ = info.publication_handle;
    if (info.publication_handle != locked_writer_) {
      ++counters_.foreign_commands;
      continue;
    }
    Command c{};
    CommandMeta meta;
    if (profile_->decodeCommand(rx_buf_.data(), c, meta) != Verdict::kOk || !finiteCommand(c)) {
      ++counters_.bad_commands;
      continue;
    }
    cmd_ = c;
    cmd_meta_ = meta;
    ++counters_.commands;
    if (first_command_ns_ == 0) first_command_ns_ = base::monotonicNs();
    if (counters_.recorded_commands < opt_.record_commands && c.mode == CommandMode::kPosition) {
      // What a position-interface robot would do with it: step from where it stands.
      const RobotState now = sim_->trueState();
      for (uint32_t i = 0; i < n_; ++i) {
        counters_.first_commands_max_offset = std::max(counters_.first_commands_max_offset,
                                                       std::abs(c.position[i] - now.position[i]));
      }
      ++counters_.recorded_commands;
    }
    if (c.mode == CommandMode::kPosition && faultEnded()) {
      const RobotState now = sim_->trueState();
      for (uint32_t i = 0; i < n_; ++i) {
        counters_.after_fault_max_offset =
            std::max(counters_.after_fault_max_offset, std::abs(c.position[i] - now.position[i]));
      }
      ++counters_.after_fault_commands;
    }
  }
}

bool DdsPeer::faultEnded() const {
  return opt_.fault_for_s > 0.0 && first_command_ns_ != 0 &&
         static_cast<double>(base::monotonicNs() - first_command_ns_) * 1e-9 >=
             opt_.fault_after_s + opt_.fault_for_s;
}

void DdsPeer::step() {
  sim_->write(cmd_);
  RobotState s;
  sim_->read(s);
  std::lock_guard lock(mutex_);
  truth_ = s;
}

void DdsPeer::publishState() {
  if (second_profile_ && locked_writer_ != 0 && !second_writer_.valid()) {
    // Created only once the daemon commands us: another commander joining a running robot.
    auto w2 = participant_->writer(command_topic_, dds_.command_qos);
    if (w2) second_writer_ = std::move(w2.value());
  }
  if (second_writer_.valid() && locked_writer_ != 0) {
    // A second commander: a disabled command, as another tool on the robot network might send.
    Command other{};
    other.joints = n_;
    other.mode = CommandMode::kDisabled;
    if (dds_write(second_writer_.get(), second_profile_->encodeCommand(
                                            other, {1, base::monotonicNs()})) == DDS_RETCODE_OK) {
      std::lock_guard lock(mutex_);
      ++counters_.second_publisher_writes;
    }
  }
  if (!publishing_.load(std::memory_order_relaxed)) return;  // relaxed: switch
  RobotState s = sim_->trueState();
  StateMeta meta;
  meta.seq = ++state_seq_;
  meta.command_seq = cmd_meta_.seq;
  meta.command_stamp_ns = cmd_meta_.stamp_ns;
  meta.fault = opt_.native_fault_bits;
  const auto fault = static_cast<PeerFault>(fault_.load(std::memory_order_relaxed));  // switch
  const uint32_t every = fault_every_.load(std::memory_order_relaxed);                // switch
  const bool started =
      opt_.fault_after_s <= 0.0 ||
      (first_command_ns_ != 0 &&
       static_cast<double>(base::monotonicNs() - first_command_ns_) * 1e-9 >= opt_.fault_after_s);
  const bool inject =
      fault != PeerFault::kNone && started && !faultEnded() && (++publish_count_ % every) == 0;
  const uint32_t fj = opt_.fault_joint;
  if (jumped_) s.position[fj] += 1.0;
  Injection inj = Injection::kNone;
  if (inject) {
    switch (fault) {
      case PeerFault::kBadCrc:
        inj = Injection::kBadCrc;
        break;
      case PeerFault::kBadHeader:
        inj = Injection::kBadHeader;
        break;
      case PeerFault::kWrongSize:
        inj = Injection::kWrongSize;
        break;
      case PeerFault::kNan:
        s.position[fj] = std::numeric_limits<double>::quiet_NaN();
        break;
      case PeerFault::kBadPosition:
        s.position[fj] = robot_.joints[fj].position_max + 10.0;
        break;
      case PeerFault::kBadVelocity:
        s.velocity[fj] = 10.0 * robot_.joints[fj].velocity_max;
        break;
      case PeerFault::kJump:
        if (!jumped_) s.position[fj] += 1.0;
        jumped_ = true;
        break;
      case PeerFault::kNanVelocity:
        s.velocity[fj] = std::numeric_limits<double>::quiet_NaN();
        break;
      case PeerFault::kNanEffort:
        for (uint32_t i = 0; i < n_; ++i)
          s.effort[i] = std::numeric_limits<double>::quiet_NaN();
        break;
      case PeerFault::kClockJump:
        clock_offset_ns_ += static_cast<int64_t>(opt_.clock_jump_s * 1e9);
        break;
      case PeerFault::kNone:
        break;
    }
  }
  // ROS 2 stamps are wall-clock time; the others count the robot's monotonic time.
  meta.source_stamp_ns =
      (dds_.profile == WireProfileKind::kRos2Control ? base::realtimeNs() : base::monotonicNs()) +
      clock_offset_ns_;
  const void* sample = profile_->encodeState(s, meta, inj);
  if (dds_write(state_writer_.get(), sample) == DDS_RETCODE_OK) {
    std::lock_guard lock(mutex_);
    ++counters_.states_published;
    if (inject) ++counters_.injected;
  }
}

void DdsPeer::run(const std::atomic<bool>& stop) {
  const auto period_ns = static_cast<int64_t>(std::llround(1e9 / motor_hz_));
  int64_t next = base::monotonicNs();
  // relaxed: a stop request; the loop only needs to see it eventually.
  while (!stop.load(std::memory_order_relaxed)) {
    if (opt_.echo) {
      // The listener answers commands; with none for 20 ms, an idle state (so that the daemon
      // can activate before it sends anything).
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::lock_guard lock(echo_mu_);
      echo_ready_ = true;
      if (counters().commands == idle_commands_) {
        step();
        publishState();
      }
      idle_commands_ = counters().commands;
      continue;
    }
    takeCommands();
    step();
    publishState();
    next += period_ns;
    base::sleepUntilMonotonicNs(next);
    const int64_t now = base::monotonicNs();
    // Far behind (a paused process, a loaded machine): resynchronise instead of bursting.
    if (now - next > 100 * period_ns) next = now;
  }
  std::lock_guard lock(echo_mu_);
  echo_ready_ = false;
}

}  // namespace drift::hal
