#include "rt/executor.hpp"

#include <algorithm>
#include <cmath>

#include "base/clock.hpp"
#include "rt/interpolation.hpp"

namespace drift::rt {

namespace {

// Single-writer counter: a plain load + store is enough (observers only read) and avoids a
// locked read-modify-write on the RT path.
inline void bump(std::atomic<uint64_t>& c, uint64_t by = 1) noexcept {
  c.store(c.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

void countReason(TelemetryBlock* t, RejectReason r) noexcept {
  const auto i = static_cast<uint32_t>(r);
  if (i < kRejectReasons) bump(t->rejected[i]);
}

}  // namespace

Executor::Executor(const config::Config& cfg, hal::RobotHal& hal, ShmSegment& seg)
    : exec_cfg_(cfg.executor),
      joint_names_([&cfg] {
        std::vector<std::string> names;
        for (const auto& j : cfg.robot.joints)
          names.push_back(j.name);
        return names;
      }()),
      motor_hz_(cfg.rates.motorHz()),
      hal_(hal),
      seg_(seg),
      tel_(seg.telemetry()),
      reader_(seg, ReaderOptions{cfg.executor.late_chunk,
                                 static_cast<int64_t>(cfg.queue.writer_lease_timeout_s * 1e9),
                                 chunkLimitsFor(cfg)}),
      board_(seg.state()),
      filter_(cfg.robot, 1.0 / cfg.rates.motorHz()),
      n_(static_cast<uint32_t>(cfg.robot.joints.size())),
      r_(cfg.rates.ticks_per_step),
      dt_(1.0 / cfg.rates.motorHz()),
      step_hz_(cfg.rates.action_hz),
      hal_damp_(hal.capabilities().damp) {
  cmd_.joints = n_;
  for (uint32_t i = 0; i < n_ && i < kMaxJoints; ++i) {
    kp_[i] = cfg.robot.joints[i].kp;
    kd_[i] = cfg.robot.joints[i].kd;
    cmd_.kp[i] = kp_[i];
    cmd_.kd[i] = kd_[i];
  }
  tel_->lifecycle.store(static_cast<uint32_t>(Lifecycle::kInactive), std::memory_order_relaxed);
}

Result<void> Executor::activate() {
  if (seg_.dims() != n_ || n_ > kMaxJoints) {
    return makeError("executor: queue dims (" + std::to_string(seg_.dims()) +
                     ") must equal the joint count (" + std::to_string(n_) + ")");
  }
  const hal::HalStatus st = hal_.read(state_);
  if (st != hal::HalStatus::kOk) {
    return makeError(std::string("executor: HAL '") + hal_.name() +
                     "' gave no initial state (status " + hal::toString(st) + ")");
  }
  if (state_.joints != n_) {
    return makeError("executor: HAL reports " + std::to_string(state_.joints) +
                     " joints, config has " + std::to_string(n_));
  }
  for (uint32_t i = 0; i < n_; ++i) {
    if (!std::isfinite(state_.position[i])) {
      return makeError("executor: initial position of joint '" + joint_names_[i] +
                       "' is not finite");
    }
  }
  filter_.reset(state_.position.data());
  hold();
  mode_ = Mode::kWaiting;
  tel_->start_ns.store(base::monotonicNs(), std::memory_order_relaxed);
  tel_->motor_hz.store(motor_hz_, std::memory_order_relaxed);
  tel_->lifecycle.store(static_cast<uint32_t>(Lifecycle::kActive), std::memory_order_relaxed);
  board_.writeFromRT(state_, cmd_.position.data(), 0, 0);
  if (observer_ != nullptr) {
    observer_->onActivate(state_, cmd_, seg_.header()->epoch.load(std::memory_order_acquire));
  }
  return {};
}

void Executor::requestEstop() noexcept {
  // acq_rel: writers that acquire the new epoch see every request made before it.
  seg_.header()->epoch.fetch_add(1, std::memory_order_acq_rel);
  estop_req_.store(true, std::memory_order_release);
}

void Executor::requestReset() noexcept {
  seg_.header()->epoch.fetch_add(1, std::memory_order_acq_rel);
  reset_req_.store(true, std::memory_order_release);
}

Lifecycle Executor::lifecycle() const noexcept {
  return static_cast<Lifecycle>(tel_->lifecycle.load(std::memory_order_relaxed));
}

FaultCode Executor::fault() const noexcept {
  return static_cast<FaultCode>(tel_->fault_code.load(std::memory_order_relaxed));
}

void Executor::enterStop(Mode m) noexcept {
  mode_ = m;
  decel_t_ = 0.0;
  const auto& v = filter_.lastVelocity();
  std::copy(v.begin(), v.end(), decel_v0_.begin());
  reader_.dropFromRT();
  tel_->current_seq.store(0, std::memory_order_relaxed);
}

void Executor::logFromRT(LogLevel level, LogEvent ev, int64_t a, int64_t b, int64_t c) noexcept {
  if (log_ == nullptr) return;
  LogRecord r;
  r.t_ns = wake_ns_;
  r.tick = tick_;
  r.a = a;
  r.b = b;
  r.c = c;
  r.event = ev;
  r.level = level;
  log_->pushFromRT(r);  // a full ring counts the record as lost; never blocks
}

void Executor::latchFault(FaultCode code) noexcept {
  if (mode_ == Mode::kFault) return;  // the first cause stays the reported one
  const auto held = static_cast<int64_t>(reader_.current().seq);
  const auto before = static_cast<int64_t>(tel_->lifecycle.load(std::memory_order_relaxed));
  enterStop(Mode::kFault);
  bump(tel_->faults);
  tel_->fault_code.store(static_cast<uint32_t>(code), std::memory_order_relaxed);
  tel_->lifecycle.store(static_cast<uint32_t>(Lifecycle::kFault), std::memory_order_relaxed);
  logFromRT(LogLevel::kError, LogEvent::kFaultLatched, static_cast<int64_t>(code), k_, held);
  logFromRT(LogLevel::kWarning, LogEvent::kLifecycle, before,
            static_cast<int64_t>(Lifecycle::kFault), static_cast<int64_t>(code));
}

void Executor::handleRequests() noexcept {
  took_estop_ = estop_req_.exchange(false, std::memory_order_acq_rel);
  if (took_estop_) latchFault(FaultCode::kEstop);
  took_reset_ = reset_req_.exchange(false, std::memory_order_acq_rel);
  saw_safe_stop_ = safe_stop_req_.load(std::memory_order_acquire);
  if (took_reset_ && mode_ == Mode::kFault && !saw_safe_stop_) {
    reader_.dropFromRT();
    // A HAL whose recovery re-ran the bring-up of what faulted clears its fault now; state_
    // already holds its measured positions, so the hold below starts from there (never a step).
    hal_.clearFaultFromRT();
    filter_.reset(state_.position.data());
    hold();
    mode_ = Mode::kWaiting;
    consecutive_missed_ = 0;
    consecutive_write_errors_ = 0;
    bump(tel_->resets);
    tel_->fault_code.store(static_cast<uint32_t>(FaultCode::kNone), std::memory_order_relaxed);
    tel_->lifecycle.store(static_cast<uint32_t>(Lifecycle::kActive), std::memory_order_relaxed);
    logFromRT(LogLevel::kInfo, LogEvent::kReset, k_,
              static_cast<int64_t>(tel_->resets.load(std::memory_order_relaxed)),
              static_cast<int64_t>(seg_.header()->epoch.load(std::memory_order_relaxed)));
    logFromRT(LogLevel::kInfo, LogEvent::kLifecycle, static_cast<int64_t>(Lifecycle::kFault),
              static_cast<int64_t>(Lifecycle::kActive), 0);
  }
  if (saw_safe_stop_ && mode_ != Mode::kStopping && mode_ != Mode::kFault) {
    enterStop(Mode::kStopping);
  }
}

void Executor::pollQueue(int64_t k, uint64_t epoch) noexcept {
  // The tick's wake-up time (CLOCK_MONOTONIC) dates the lease heartbeat; 0 (tick-by-tick
  // tests) makes the reader read the clock itself.
  const PollResult p = reader_.pollFromRT(k, epoch, wake_ns_ > 0 ? wake_ns_ : -1);
  poll_ = p;
  if (p.superseded_seq != 0) countReason(tel_, RejectReason::kSuperseded);
  if (p.event == PollResult::Event::kRejected) {
    countReason(tel_, p.reason);
    if (p.reason == RejectReason::kLate) {
      bump(tel_->late_rejected);
      logFromRT(LogLevel::kWarning, LogEvent::kLateChunk, static_cast<int64_t>(p.seq), k, 0);
    } else {
      // Rate-limited: the 1st, 2nd, 4th, 8th ... rejection gets a line naming how many were
      // suppressed since the previous one; the counters count all of them.
      ++rejections_;
      if ((rejections_ & (rejections_ - 1)) == 0) {
        logFromRT(LogLevel::kWarning, LogEvent::kChunkRejected, static_cast<int64_t>(p.reason),
                  static_cast<int64_t>(p.seq),
                  static_cast<int64_t>(rejections_ - rejections_logged_ - 1));
        rejections_logged_ = rejections_;
      }
    }
    return;
  }
  if (p.event != PollResult::Event::kAdopted) return;
  const ChunkView& c = reader_.current();
  bump(tel_->adopted);
  if (p.late) {
    bump(tel_->late_accepted);
    logFromRT(LogLevel::kWarning, LogEvent::kLateChunk, static_cast<int64_t>(c.seq), p.delay, 1);
  }
  tel_->last_delay.store(p.delay, std::memory_order_relaxed);
  const uint64_t idx = tel_->adoption_count.load(std::memory_order_relaxed) + 1;
  AdoptionRecord& rec = tel_->adoptions[(idx - 1) % kAdoptionLog];
  // index 0 marks the record as being rewritten; readers re-check it after copying.
  rec.index.store(0, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  rec.seq.store(c.seq, std::memory_order_relaxed);
  rec.step.store(k, std::memory_order_relaxed);
  rec.obs_step.store(c.obs_step, std::memory_order_relaxed);
  rec.start_step.store(c.start_step, std::memory_order_relaxed);
  rec.delay.store(p.delay, std::memory_order_relaxed);
  rec.late.store(p.late ? 1U : 0U, std::memory_order_relaxed);
  rec.prefix_len.store(c.prefix_len, std::memory_order_relaxed);
  if (p.has_seam) {
    // Inside the committed prefix the rows are bit-identical, so the position seam is 0; the
    // slope seam is too when the interpolation segment [k, k+1] is committed as well (at the
    // prefix's last row the next row is already a generated one).
    const bool inside = c.prefix_len > 0 && !p.late;
    const bool segment_inside = k + 1 < c.start_step + static_cast<int64_t>(c.prefix_len);
    const double seam = std::max(static_cast<double>(p.seam_pos),
                                 segment_inside ? static_cast<double>(p.seam_slope) : 0.0);
    auto& max_seam = inside ? tel_->max_seam_inside_prefix : tel_->max_seam_outside_prefix;
    bump(inside ? tel_->seams_inside_prefix : tel_->seams_outside_prefix);
    if (inside && seam != 0.0) bump(tel_->seams_inside_nonzero);
    if (seam > max_seam.load(std::memory_order_relaxed))
      max_seam.store(seam, std::memory_order_relaxed);
  }
  rec.seam_pos.store(p.has_seam ? p.seam_pos : -1.0f, std::memory_order_relaxed);
  rec.seam_slope.store(p.has_seam ? p.seam_slope : -1.0f, std::memory_order_relaxed);
  // release: the record's fields happen-before a reader that acquires its index / the count.
  rec.index.store(idx, std::memory_order_release);
  tel_->adoption_count.store(idx, std::memory_order_release);
}

bool Executor::trackRow(int64_t k, double u) noexcept {
  const ChunkView& c = reader_.current();
  if (!c.covers(k)) return false;
  const uint32_t d = reader_.dims();
  float* rm1 = rows_.data();
  float* r0 = rows_.data() + d;
  float* r1 = rows_.data() + 2 * d;
  float* r2 = rows_.data() + 3 * d;
  const auto mode = exec_cfg_.interpolation;
  bool bad = false;
  auto fetch = [&](int64_t step, float* out) -> const float* {
    const RowStatus s = reader_.readRowFromRT(step, out);
    if (s == RowStatus::kOk) return out;
    if (s == RowStatus::kTorn) {
      countReason(tel_, RejectReason::kTorn);
      bad = true;
    } else if (s == RowStatus::kNonFinite) {
      countReason(tel_, RejectReason::kNonFinite);
      bad = true;
    }
    return nullptr;
  };
  const float* p0 = fetch(k, r0);
  const float* p1 = (!bad && mode != config::Interpolation::kHold) ? fetch(k + 1, r1) : nullptr;
  const float* pm1 = (!bad && mode == config::Interpolation::kCubic) ? fetch(k - 1, rm1) : nullptr;
  const float* p2 = (!bad && mode == config::Interpolation::kCubic) ? fetch(k + 2, r2) : nullptr;
  if (bad || p0 == nullptr) {
    // A chunk with a torn or non-finite row is dropped whole: nothing of it reaches a motor.
    reader_.dropFromRT();
    tel_->current_seq.store(0, std::memory_order_relaxed);
    return false;
  }
  interpolateRow(mode, pm1, p0, p1, p2, u, step_hz_, n_, pos_.data(), vel_.data());
  const auto& last = filter_.lastPosition();
  cmd_.mode = hal::CommandMode::kPosition;
  for (uint32_t j = 0; j < n_; ++j) {
    const bool valid = c.mask[j] != 0;
    cmd_.position[j] = valid ? pos_[j] : last[j];
    cmd_.velocity[j] = valid ? vel_[j] : 0.0;
    cmd_.effort[j] = 0.0;
    cmd_.kp[j] = kp_[j];
    cmd_.kd[j] = kd_[j];
  }
  tel_->current_seq.store(c.seq, std::memory_order_relaxed);
  return true;
}

void Executor::hold() noexcept {
  const auto& last = filter_.lastPosition();
  cmd_.mode = hal::CommandMode::kPosition;
  for (uint32_t j = 0; j < n_; ++j) {
    cmd_.position[j] = last[j];
    cmd_.velocity[j] = 0.0;
    cmd_.effort[j] = 0.0;
    cmd_.kp[j] = kp_[j];
    cmd_.kd[j] = kd_[j];
  }
}

void Executor::decelerate(bool damp) noexcept {
  decel_t_ += dt_;
  const double scale = std::max(0.0, 1.0 - decel_t_ / exec_cfg_.decelerate_time_s);
  if (damp) {
    cmd_.mode = hal::CommandMode::kDamp;
    for (uint32_t j = 0; j < n_; ++j) {
      cmd_.position[j] = state_.position[j];
      cmd_.velocity[j] = 0.0;
      cmd_.effort[j] = 0.0;
      cmd_.kp[j] = 0.0;
      cmd_.kd[j] = exec_cfg_.damp_kd;
    }
  } else {
    const auto& last = filter_.lastPosition();
    cmd_.mode = hal::CommandMode::kPosition;
    for (uint32_t j = 0; j < n_; ++j) {
      const double v = decel_v0_[j] * scale;
      cmd_.position[j] = last[j] + v * dt_;
      cmd_.velocity[j] = v;
      cmd_.effort[j] = 0.0;
      cmd_.kp[j] = kp_[j];
      cmd_.kd[j] = kd_[j];
    }
  }
  if (scale == 0.0 && safe_stop_req_.load(std::memory_order_relaxed) &&
      !safe_stopped_.load(std::memory_order_relaxed)) {
    safe_stopped_.store(true, std::memory_order_release);
    logFromRT(LogLevel::kInfo, LogEvent::kSafeStop, k_, 0, 0);
  }
}

void Executor::tickFromRT(uint64_t tick, int64_t deadline_ns, int64_t wake_ns) noexcept {
  const auto k = static_cast<int64_t>(tick / r_);
  const double u = static_cast<double>(tick % r_) / r_;
  tick_ = tick;
  wake_ns_ = wake_ns;
  k_ = k;

  const int64_t late_ns = std::max<int64_t>(0, wake_ns - deadline_ns);
  const auto bin = std::min<int64_t>(late_ns / 1000, kLatencyBins - 1);
  bump(tel_->lateness_hist[bin]);
  if (late_ns > tel_->max_lateness_ns.load(std::memory_order_relaxed)) {
    tel_->max_lateness_ns.store(late_ns, std::memory_order_relaxed);
  }

  poll_ = PollResult{};
  const hal::HalStatus rs = hal_.read(state_);
  read_status_ = rs;
  if (rs == hal::HalStatus::kFault) latchFault(FaultCode::kHalFault);
  if (rs == hal::HalStatus::kStale) {
    latchFault(FaultCode::kHalStale);
    hal_was_stale_ = true;
  } else if (rs == hal::HalStatus::kOk && hal_was_stale_) {
    // A robot that comes back (a restarted one may stand anywhere): the hold pose is re-seeded
    // from its measured state, never the pose held when it vanished (docs/safety.md).
    hal_was_stale_ = false;
    filter_.reset(state_.position.data());
    decel_v0_.fill(0.0);
  }
  if (rs == hal::HalStatus::kError) bump(tel_->hal_read_errors);

  handleRequests();
  const uint64_t epoch = seg_.header()->epoch.load(std::memory_order_acquire);
  tel_->current_epoch.store(epoch, std::memory_order_relaxed);

  if (mode_ == Mode::kWaiting || mode_ == Mode::kTracking || mode_ == Mode::kUnderrun) {
    pollQueue(k, epoch);
    if (trackRow(k, u)) {
      mode_ = Mode::kTracking;
    } else {
      if (mode_ == Mode::kTracking) {
        const auto ran_out = static_cast<int64_t>(reader_.current().seq);
        enterStop(Mode::kUnderrun);
        bump(tel_->underruns);
        logFromRT(LogLevel::kWarning, LogEvent::kUnderrunStart, k, ran_out,
                  static_cast<int64_t>(tel_->underruns.load(std::memory_order_relaxed)));
      }
      if (mode_ == Mode::kUnderrun) {
        bump(tel_->underrun_ticks);
        switch (exec_cfg_.underrun) {
          case config::UnderrunPolicy::kHold:
            hold();
            break;
          case config::UnderrunPolicy::kDecelerate:
            decelerate(false);
            break;
          case config::UnderrunPolicy::kDamp:
            decelerate(hal_damp_);
            break;
        }
      } else {
        hold();
      }
    }
  } else {
    decelerate(mode_ == Mode::kFault && exec_cfg_.fault_state == config::SafeState::kDamp &&
               hal_damp_);
  }

  double err = 0.0;
  const auto& last = filter_.lastPosition();
  for (uint32_t j = 0; j < n_; ++j)
    err = std::max(err, std::abs(state_.position[j] - last[j]));
  if (err > tel_->max_tracking_error.load(std::memory_order_relaxed)) {
    tel_->max_tracking_error.store(err, std::memory_order_relaxed);
  }
  if (exec_cfg_.max_tracking_error > 0.0 && err > exec_cfg_.max_tracking_error &&
      mode_ == Mode::kTracking) {
    latchFault(FaultCode::kTrackingError);
    decelerate(false);
  }

  const FilterReport rep = filter_.applyFromRT(cmd_);
  clamps_ = rep.clamps;
  clamp_limits_ = rep.limits;
  if (rep.clamps != 0) bump(tel_->safety_clamps, rep.clamps);
  if (rep.nonfinite) {
    bump(tel_->nonfinite_blocked);
    latchFault(FaultCode::kNonFinite);
  }

  write_status_ = hal_.write(cmd_);
  if (write_status_ != hal::HalStatus::kOk) {
    bump(tel_->hal_write_errors);
    if (++consecutive_write_errors_ >= 10) latchFault(FaultCode::kHalWrite);
  } else {
    consecutive_write_errors_ = 0;
  }
  publish(tick, k);
  if (observer_ != nullptr) notifyObserver(deadline_ns, epoch);
}

void Executor::notifyObserver(int64_t deadline_ns, uint64_t epoch) noexcept {
  TickView v;
  v.tick = tick_;
  v.k = k_;
  v.deadline_ns = deadline_ns;
  v.wake_ns = wake_ns_;
  v.read_status = read_status_;
  v.write_status = write_status_;
  v.state = &state_;
  v.cmd = &cmd_;
  v.poll = &poll_;
  v.current = &reader_.current();
  v.seen_latest = reader_.seenLatest();
  v.epoch = epoch;
  v.lifecycle = lifecycle();
  v.fault = fault();
  v.took_estop = took_estop_;
  v.took_reset = took_reset_;
  v.saw_safe_stop = saw_safe_stop_;
  v.clamps = clamps_;
  v.executor = this;
  v.clamp_limits = clamp_limits_;
  observer_->onTickFromRT(v);
}

void Executor::noteTimingFromRT(uint64_t missed) noexcept {
  if (observer_ != nullptr) observer_->onTimingFromRT(tick_, missed);
  if (missed == 0) {
    consecutive_missed_ = 0;
    return;
  }
  bump(tel_->overruns, missed);
  ++consecutive_missed_;
  if (consecutive_missed_ > tel_->max_consecutive_overruns.load(std::memory_order_relaxed)) {
    tel_->max_consecutive_overruns.store(consecutive_missed_, std::memory_order_relaxed);
  }
  if (consecutive_missed_ >= exec_cfg_.overrun_limit) latchFault(FaultCode::kOverruns);
}

void Executor::publish(uint64_t tick, int64_t k) noexcept {
  board_.writeFromRT(state_, cmd_.position.data(), tick, k);
  bump(tel_->ticks);
  tel_->current_step.store(k, std::memory_order_relaxed);
  tel_->last_tick_ns.store(state_.stamp_ns, std::memory_order_relaxed);
}

void Executor::snapshotFromRT(ExecutorSnapshot& out) const noexcept {
  out.tick = tick_;
  // relaxed: stored by this thread on this tick (an epoch bumped since belongs to a request the
  // next tick takes, which the recording holds).
  out.epoch = tel_->current_epoch.load(std::memory_order_relaxed);
  out.mode = static_cast<uint8_t>(mode_);
  out.lifecycle = tel_->lifecycle.load(std::memory_order_relaxed);
  out.fault = tel_->fault_code.load(std::memory_order_relaxed);
  out.decel_t = decel_t_;
  out.decel_v0 = decel_v0_;
  out.filter_pos = filter_.lastPosition();
  out.filter_vel = filter_.lastVelocity();
  out.consecutive_missed = consecutive_missed_;
  out.consecutive_write_errors = consecutive_write_errors_;
  out.hal_was_stale = hal_was_stale_;
  out.hal_damp = hal_damp_;
  // relaxed: written by this thread.
  out.safe_stopped = safe_stopped_.load(std::memory_order_relaxed);
  out.rejections = rejections_;
  out.rejections_logged = rejections_logged_;
  out.state = state_;
  out.cmd = cmd_;
  reader_.snapshotFromRT(out.reader);
}

Result<void> Executor::restore(const ExecutorSnapshot& s, uint32_t held_slot,
                               uint32_t candidate_slot) {
  if (s.mode > static_cast<uint8_t>(Mode::kStopping)) {
    return makeError("executor restore: mode " + std::to_string(s.mode) + " is unknown");
  }
  if (auto r = reader_.restore(s.reader, held_slot, candidate_slot); !r) return r;
  mode_ = static_cast<Mode>(s.mode);
  decel_t_ = s.decel_t;
  decel_v0_ = s.decel_v0;
  filter_.restore(s.filter_pos, s.filter_vel);
  consecutive_missed_ = s.consecutive_missed;
  consecutive_write_errors_ = s.consecutive_write_errors;
  hal_was_stale_ = s.hal_was_stale;
  hal_damp_ = s.hal_damp;
  safe_stopped_.store(s.safe_stopped, std::memory_order_release);  // release: as the RT store
  rejections_ = s.rejections;
  rejections_logged_ = s.rejections_logged;
  state_ = s.state;
  cmd_ = s.cmd;
  tick_ = s.tick;
  tel_->lifecycle.store(s.lifecycle, std::memory_order_relaxed);
  tel_->fault_code.store(s.fault, std::memory_order_relaxed);
  tel_->current_seq.store(reader_.current().seq, std::memory_order_relaxed);
  tel_->current_step.store(static_cast<int64_t>(s.tick / r_), std::memory_order_relaxed);
  return {};
}

}  // namespace drift::rt
