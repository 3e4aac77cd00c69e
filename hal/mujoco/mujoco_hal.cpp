#include "hal/mujoco/mujoco_hal.hpp"

#include <algorithm>
#include <cmath>

#include "base/clock.hpp"
#include "hal/mujoco/renderer.hpp"

namespace drift::hal {

MujocoHal::MujocoHal(const config::Config& cfg)
    : robot_(cfg.robot),
      cfg_(cfg.hal.mujoco.value_or(config::MujocoHalConfig{})),
      period_s_(1.0 / cfg.rates.motorHz()),
      ticks_per_step_(cfg.rates.ticks_per_step),
      n_(static_cast<uint32_t>(cfg.robot.joints.size())) {}

MujocoHal::~MujocoHal() {
  if (renderer_) renderer_->stop();
}

Result<void> MujocoHal::configure() {
  if (n_ == 0 || n_ > kMaxJoints) return makeError("mujoco: joint count out of range");
  auto m = loadMjcf(cfg_.model);
  if (!m) return makeError(m.error());
  model_ = std::move(m.value());
  auto ix = indexScene(model_.get(), robot_, cfg_.model);
  if (!ix) return makeError(ix.error());
  ix_ = std::move(ix.value());
  // The HAL owns the timestep: one tick is exactly `substeps` steps (the lock-step contract).
  model_->opt.timestep = period_s_ / cfg_.substeps;
  auto d = makeMjData(model_.get());
  if (!d) return makeError(d.error());
  data_ = std::move(d.value());
  q0_ = cfg_.initial_position;
  if (q0_.empty()) {
    for (uint32_t i = 0; i < n_; ++i)
      q0_.push_back(model_->qpos0[ix_.qpos[i]]);
  }
  ff_.assign(n_, 0.0);
  resetScene(model_.get(), data_.get(), ix_, cfg_, q0_);
  truth_ = SceneTruth{};
  truth_.joints = n_;
  publishTruth();
  if (!cfg_.cameras.empty()) {
    auto r = MujocoRenderer::create(model_.get(), cfg_, n_, period_s_, ticks_per_step_);
    if (!r) return makeError(r.error());
    renderer_ = std::move(r.value());
  }
  return {};
}

Result<void> MujocoHal::activate() {
  if (!model_) return makeError("mujoco: activate() before configure()");
  if (renderer_) {
    if (auto r = renderer_->start(); !r) return r;
    renderer_->postFromRT(data_.get(), truth_.ticks, truth_.q.data());
  }
  active_ = true;
  return {};
}

Result<void> MujocoHal::deactivate() {
  active_ = false;
  if (renderer_) renderer_->stop();
  return {};
}

MujocoRenderStats MujocoHal::renderStats() const {
  return renderer_ ? renderer_->stats() : MujocoRenderStats{};
}

HalStatus MujocoHal::read(RobotState& state) noexcept {
  state.joints = n_;
  for (uint32_t i = 0; i < n_; ++i) {
    state.position[i] = data_->qpos[ix_.qpos[i]];
    state.velocity[i] = data_->qvel[ix_.dof[i]];
    state.effort[i] = data_->actuator_force[ix_.actuator[i]] + ff_[i];
  }
  state.stamp_ns = base::monotonicNs();
  return HalStatus::kOk;
}

void MujocoHal::applyCommand(const Command& cmd) noexcept {
  for (uint32_t i = 0; i < n_; ++i) {
    const int a = ix_.actuator[i];
    double kp = cmd.kp[i];
    double kd = cmd.kd[i];
    double ff = cmd.effort[i];
    if (cmd.mode == CommandMode::kDamp) {
      kp = 0.0;
      ff = 0.0;
    } else if (cmd.mode == CommandMode::kDisabled) {
      kp = 0.0;
      kd = 0.0;
      ff = 0.0;
    }
    // force = gain * ctrl + bias0 + bias1 * q + bias2 * qd = kp (q* - q) - kd qd.
    model_->actuator_gainprm[static_cast<ptrdiff_t>(a) * mjNGAIN] = kp;
    model_->actuator_biasprm[static_cast<ptrdiff_t>(a) * mjNBIAS + 1] = -kp;
    model_->actuator_biasprm[static_cast<ptrdiff_t>(a) * mjNBIAS + 2] = -kd;
    data_->ctrl[a] = cmd.position[i];
    const double lim = robot_.joints[i].effort_max;
    ff_[i] =
        cmd.mode == CommandMode::kPosition ? std::clamp(kd * cmd.velocity[i] + ff, -lim, lim) : 0.0;
  }
}

HalStatus MujocoHal::write(const Command& cmd) noexcept {
  if (!active_ || cmd.joints != n_) return HalStatus::kError;
  applyCommand(cmd);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  for (uint32_t s = 0; s < cfg_.substeps; ++s) {
    // mj_step1/mj_step2 instead of mj_step: the bias forces of this state (qfrc_bias, from
    // step1) are what the controller compensates before the actuation is integrated.
    // RT-safe: MuJoCo computes in mjData's preallocated arena and allocates nothing per step.
    mj_step1(m, d);
    for (uint32_t i = 0; i < n_; ++i) {
      const int v = ix_.dof[i];
      d->qfrc_applied[v] = ff_[i] + (cfg_.gravity_compensation ? d->qfrc_bias[v] : 0.0);
    }
    mj_step2(m, d);
  }
  publishTruth();
  if (renderer_) renderer_->postFromRT(d, truth_.ticks, truth_.q.data());
  return HalStatus::kOk;
}

void MujocoHal::publishTruth() noexcept {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  SceneTruth& t = truth_;
  if (active_) ++t.ticks;
  t.sim_time = d->time;
  for (uint32_t i = 0; i < n_; ++i)
    t.q[i] = d->qpos[ix_.qpos[i]];
  for (int k = 0; k < 3; ++k)
    t.cube_pos[k] = d->qpos[ix_.cube_qpos + k];
  for (int k = 0; k < 4; ++k)
    t.cube_quat[k] = d->qpos[ix_.cube_qpos + 3 + k];
  // mj_step2 leaves the contacts of the state before its integration: one tick late at most.
  const ContactCounts c = countContacts(m, d, ix_);
  t.contacts = c.total;
  t.finger_contacts = c.fingers;
  if (active_) {  // counters per simulated tick; configure() only publishes the start
    t.max_contacts = std::max(t.max_contacts, c.total);
    if (c.fingers > 0) ++t.contact_ticks;
    if (c.table > 0) ++t.cube_table_ticks;
    if (c.fingers >= 2 && c.table == 0) ++t.grasp_ticks;
  }
  const TaskState task = evaluateTask(m, d, ix_);
  t.success = task.success() ? 1 : 0;
  if (!task.success()) {
    t.success_since = -1.0;
  } else if (t.success_since < 0.0) {
    t.success_since = d->time;
  }
  if (task.success() && t.succeeded == 0) {
    t.succeeded = 1;
    t.first_success_time = d->time;
  }
  truth_board_.writeFromRT(t);
}

}  // namespace drift::hal
