#include "daemon/config_reload.hpp"

#include <yaml-cpp/yaml.h>

namespace drift::daemon {

namespace {

class Differ {
 public:
  explicit Differ(std::vector<std::string>& out) : out_(out) {}
  template <typename T>
  void cmp(const std::string& key, const T& a, const T& b) {
    if (!(a == b)) out_.push_back(key);
  }
  void raw(const std::string& key, const config::RawSection& a, const config::RawSection& b) {
    const std::string da = a.present() ? YAML::Dump(a.node) : std::string();
    const std::string db = b.present() ? YAML::Dump(b.node) : std::string();
    if (da != db) out_.push_back(key);
  }

 private:
  std::vector<std::string>& out_;
};

void diffRefused(const config::Config& a, const config::Config& b, Differ& d) {
  d.cmp("robot.name", a.robot.name, b.robot.name);
  if (a.robot.joints.size() != b.robot.joints.size()) {
    d.cmp("robot.joints", a.robot.joints.size(), b.robot.joints.size());
  } else {
    for (size_t i = 0; i < a.robot.joints.size(); ++i) {
      const auto& ja = a.robot.joints[i];
      const auto& jb = b.robot.joints[i];
      const std::string p = "robot.joints[" + std::to_string(i) + "].";
      d.cmp(p + "name", ja.name, jb.name);
      d.cmp(p + "position_limits", std::make_pair(ja.position_min, ja.position_max),
            std::make_pair(jb.position_min, jb.position_max));
      d.cmp(p + "velocity_limit", ja.velocity_max, jb.velocity_max);
      d.cmp(p + "acceleration_limit", ja.acceleration_max, jb.acceleration_max);
      d.cmp(p + "effort_limit", ja.effort_max, jb.effort_max);
      d.cmp(p + "kp", ja.kp, jb.kp);
      d.cmp(p + "kd", ja.kd, jb.kd);
    }
  }
  d.cmp("rates.action_hz", a.rates.action_hz, b.rates.action_hz);
  d.cmp("rates.ticks_per_step", a.rates.ticks_per_step, b.rates.ticks_per_step);
  d.cmp("rt.priority", a.rt.priority, b.rt.priority);
  d.cmp("rt.cpus", a.rt.cpus, b.rt.cpus);
  d.cmp("rt.nonrt_cpus", a.rt.nonrt_cpus, b.rt.nonrt_cpus);
  d.cmp("rt.enforce", a.rt.enforce, b.rt.enforce);
  d.cmp("rt.lock_memory", a.rt.lock_memory, b.rt.lock_memory);
  d.cmp("rt.stack_prefault_kib", a.rt.stack_prefault_kib, b.rt.stack_prefault_kib);
  d.cmp("queue.shm_name", a.queue.shm_name, b.queue.shm_name);
  d.cmp("queue.horizon", a.queue.horizon, b.queue.horizon);
  d.cmp("queue.dims", a.queue.dims, b.queue.dims);
  d.cmp("queue.capacity", a.queue.capacity, b.queue.capacity);
  d.cmp("queue.mode", a.queue.mode, b.queue.mode);
  d.cmp("queue.group", a.queue.group, b.queue.group);
  d.cmp("queue.writer_lease_timeout_s", a.queue.writer_lease_timeout_s,
        b.queue.writer_lease_timeout_s);
  const auto& ea = a.executor;
  const auto& eb = b.executor;
  d.cmp("executor.interpolation", ea.interpolation, eb.interpolation);
  d.cmp("executor.underrun", ea.underrun, eb.underrun);
  d.cmp("executor.decelerate_time_s", ea.decelerate_time_s, eb.decelerate_time_s);
  d.cmp("executor.damp_kd", ea.damp_kd, eb.damp_kd);
  d.cmp("executor.overrun_limit", ea.overrun_limit, eb.overrun_limit);
  d.cmp("executor.late_chunk", ea.late_chunk, eb.late_chunk);
  d.cmp("executor.reject_margin", ea.reject_margin, eb.reject_margin);
  d.cmp("executor.reject_velocity_factor", ea.reject_velocity_factor, eb.reject_velocity_factor);
  d.cmp("executor.fault_state", ea.fault_state, eb.fault_state);
  d.cmp("executor.max_tracking_error", ea.max_tracking_error, eb.max_tracking_error);
  d.cmp("hal.type", a.hal.type, b.hal.type);
  const auto& sa = a.hal.sim;
  const auto& sb = b.hal.sim;
  d.cmp("hal.sim.seed", sa.seed, sb.seed);
  d.cmp("hal.sim.initial_position", sa.initial_position, sb.initial_position);
  d.cmp("hal.sim.inertia", sa.inertia, sb.inertia);
  d.cmp("hal.sim.damping", sa.damping, sb.damping);
  d.cmp("hal.sim.coulomb_friction", sa.coulomb_friction, sb.coulomb_friction);
  d.cmp("hal.sim.position_noise", sa.position_noise, sb.position_noise);
  d.cmp("hal.sim.velocity_noise", sa.velocity_noise, sb.velocity_noise);
  d.cmp("hal.sim.command_latency_ticks", sa.command_latency_ticks, sb.command_latency_ticks);
  d.cmp("hal.sim.substeps", sa.substeps, sb.substeps);
  d.raw("hal.can", a.hal.can, b.hal.can);
  d.raw("hal.dds", a.hal.dds, b.hal.dds);
  d.cmp("policy.source", a.policy.source, b.policy.source);
  const auto& ta = a.policy.trajectory;
  const auto& tb = b.policy.trajectory;
  d.cmp("policy.trajectory.file", a.resolvePath(ta.file), b.resolvePath(tb.file));
  d.cmp("policy.trajectory.loop", ta.loop, tb.loop);
  d.cmp("policy.trajectory.approach_time_s", ta.approach_time_s, tb.approach_time_s);
  d.cmp("policy.trajectory.republish_rows", ta.republish_rows, tb.republish_rows);
  d.raw("policy.builtin", a.policy.builtin, b.policy.builtin);
  d.raw("policy.external", a.policy.external, b.policy.external);
  d.cmp("telemetry.delay_log", a.telemetry.delay_log, b.telemetry.delay_log);
}

}  // namespace

ReloadPlan planReload(const config::Config& running, const config::Config& loaded) {
  ReloadPlan plan;
  Differ applied(plan.applied);
  applied.cmp("logging.level", running.logging.level, loaded.logging.level);
  applied.cmp("telemetry.status_period_s", running.telemetry.status_period_s,
              loaded.telemetry.status_period_s);
  Differ refused(plan.refused);
  diffRefused(running, loaded, refused);
  return plan;
}

std::string joinKeys(const std::vector<std::string>& keys) {
  std::string s;
  for (const auto& k : keys) {
    if (!s.empty()) s += ", ";
    s += k;
  }
  return s;
}

}  // namespace drift::daemon
