#include "daemon/wiring.hpp"

#include <sched.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "base/clock.hpp"
#include "config/yaml_load.hpp"
#include "hal/hal_factory.hpp"
#include "hal/mujoco/mujoco_hal.hpp"
#include "policy/head/isa.hpp"
#include "policy/source/mujoco_expert_source.hpp"
#include "policy/worker/inference_worker.hpp"

namespace drift::daemon {

Wiring::~Wiring() {
  // Reverse of build(): the writers stop before the loop, the loop before the HAL. Telemetry
  // first: its last sample is the state the daemon stopped in.
  if (dds_telemetry_) dds_telemetry_->stop();
  stopSources();
  loop_.reset();
  deactivateHal();
}

Result<void> Wiring::applyRtSettings() {
  env_ = rt::probeRtEnvironment();
  log_.info(env_.describe());
  // The release binary is baseline x86-64; which GEMM kernels the head runs on this CPU is
  // decided at run time (policy/head/isa.hpp, DRIFT_ISA overrides).
  log_.info("policy head kernels: " + policy::describeIsa());
  if (cfg_.rt.enforce && !env_.preempt_rt) {
    log_.warning("rt.enforce is set but the kernel is not PREEMPT_RT; latency is best effort");
  }
  if (cfg_.rt.lock_memory) {
    auto r = rt::lockMemory();
    memory_locked_ = r.ok();
    if (!r) {
      if (cfg_.rt.enforce) return makeError(r.error());
      log_.warning(r.error());
    }
  }
  // Every thread created from here on inherits the main thread's affinity: the inference
  // worker and the head's pool included. With the executor pinned and nonrt_cpus not given,
  // they get the CPUs the executor does not use, so that no inference work runs between the
  // executor's timer and its wake-up on its CPU.
  const std::vector<int> nonrt = rt::nonRtCpus(cfg_.rt, config::onlineCpus());
  if (!nonrt.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : nonrt)
      CPU_SET(c, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
      auto e = errnoError(
          "cannot pin non-RT threads to CPUs " + config::describeCpus(nonrt) +
          (cfg_.rt.nonrt_cpus.empty() ? " (the CPUs not in rt.cpus)" : " (rt.nonrt_cpus)"));
      if (cfg_.rt.enforce) return e;
      log_.warning(e.message);
    } else if (cfg_.rt.nonrt_cpus.empty()) {
      log_.info("non-RT threads on CPUs " + config::describeCpus(nonrt) +
                " (the online CPUs not in rt.cpus; rt.nonrt_cpus overrides)");
    }
  }
  return {};
}

Result<void> Wiring::build(config::Config cfg) {
  cfg_ = std::move(cfg);
  if (auto r = applyRtSettings(); !r) return r;

  auto seg = rt::ShmSegment::create(cfg_.queue.shm_name, rt::segmentSpecFor(cfg_),
                                    rt::CreateOptions{cfg_.queue.mode, cfg_.queue.group});
  if (!seg) return makeError(seg.error());
  seg_.emplace(std::move(seg.value()));

  auto hal = hal::makeHal(cfg_);
  if (!hal) return makeError(hal.error());
  hal_ = std::move(hal.value());
  if (auto r = hal_->configure(); !r) return makeError("HAL '" + hal_->name() + "': " + r.error());
  const std::vector<std::string> refused = hal_counters_.attach(*seg_->telemetry(), *hal_);
  if (!refused.empty()) {
    std::string names;
    for (const auto& n : refused)
      names += (names.empty() ? "" : ", ") + n;
    log_.warning("HAL '" + hal_->name() + "': " + std::to_string(refused.size()) +
                 " counter(s) not exported to telemetry (name over " +
                 std::to_string(hal::HalCounterList::kNameMax) +
                 " characters, duplicate, or no slot left): " + names);
  }

  auto source = policy::makeChunkSource(cfg_, *seg_);
  if (!source) return makeError(source.error());
  source_ = std::move(source.value());
  // The expert plans from the scene's ground truth, which only the MuJoCo HAL has.
  if (auto* ex = dynamic_cast<policy::MujocoExpertSource*>(source_.get())) {
    const auto* mj = dynamic_cast<const hal::MujocoHal*>(hal_.get());
    if (mj == nullptr)
      return makeError(cfg_.file + ": policy.source mujoco_expert needs hal.type mujoco");
    ex->attachTruth(&mj->truth());
  }
  if (auto r = buildVision(); !r) return r;

  auto bridge = DdsTelemetryBridge::create(cfg_, hal_->name(), log_);
  if (!bridge) return makeError(bridge.error());
  dds_telemetry_ = std::move(bridge.value());
  exec_ = std::make_unique<rt::Executor>(cfg_, *hal_, *seg_);
  exec_->attachLog(&ring_);
  if (cfg_.recording.enabled) {
    auto rec = record::Recorder::create(cfg_, *seg_);
    if (!rec) return makeError(rec.error());
    recorder_ = std::move(rec.value());
    if (const auto* mj = dynamic_cast<const hal::MujocoHal*>(hal_.get())) {
      recorder_->attachTruth(mj->truth());
    }
    exec_->attachObserver(recorder_.get());
    wireRecorderInputs();
    log_.info("recording: episodes go to " + cfg_.recording.dir +
              (cfg_.recording.autostart ? " (the first starts at activation)"
                                        : " (driftctl record start)"));
  }
  loop_ = std::make_unique<rt::RtLoop>(*exec_, cfg_.rt, cfg_.rates);
  if (auto* worker = dynamic_cast<policy::InferenceWorker*>(source_.get());
      worker != nullptr && worker->config().latency.lockstep()) {
    // The config admits sim_steps only with hal.type sim or mujoco (policy_builtin.cpp).
    lockstep_ = std::make_unique<rt::SimLockstep>();
    worker->attachLockstep(lockstep_.get());
    loop_->attachLockstep(lockstep_.get());
    log_.warning("policy.builtin.inject_latency sim_steps: the RT loop waits for the worker (" +
                 std::to_string(worker->config().latency.lockstepSteps()) +
                 " action steps of exact delay): an evaluation mode, simulated robots only");
  }
  log_.info("lifecycle: unconfigured -> inactive (config " + cfg_.file + ", shm " +
            cfg_.queue.shm_name + ")");
  return {};
}

void Wiring::wireRecorderInputs() {
  // Camera frames: the MuJoCo HAL's rendered cameras, else drift-vision's (the features' board).
  std::string board;
  if (cfg_.hal.mujoco && !cfg_.hal.mujoco->cameras.empty()) {
    board = cfg_.hal.mujoco->observation_board;
  } else if (vision_) {
    board = vision_->observations().name();
  }
  if (!board.empty() && cfg_.recording.cameras_enabled) {
    recorder_->setCameraBoard(board);
    log_.info("recording: camera frames from the observation board " + board);
  }
  if (auto* worker = dynamic_cast<policy::InferenceWorker*>(source_.get())) {
    recorder_->setProvenanceSource([worker] {
      std::vector<record::ChunkProvenance> out;
      for (const auto& p : worker->recentChunks()) {
        out.push_back({p.chunk_seq, p.k0, p.obs_step, p.feature_seq, p.frame_seq0, p.obs_capture_ns,
                       p.obs_state_ns, p.request_ns, p.publish_ns});
      }
      return out;
    });
  }
}

Result<void> Wiring::buildVision() {
  auto* worker = dynamic_cast<policy::InferenceWorker*>(source_.get());
  if (worker == nullptr) {
    if (!cfg_.cameras.empty()) {
      log_.warning("cameras: ignored: cameras feed policy.features of the builtin source");
    }
    return {};
  }
  const policy::FeatureSourceConfig& f = worker->config().features;
  if (f.kind == policy::FeatureSourceKind::kMujoco) {
    // Config parsing required hal.type mujoco.
    const auto* mj = dynamic_cast<const hal::MujocoHal*>(hal_.get());
    if (mj == nullptr)
      return makeError(cfg_.file + ": policy.features.source mujoco needs hal.type mujoco");
    mujoco_features_ = std::make_unique<policy::MujocoFeatures>(mj->truth(), f, worker->vlDim());
    worker->attachFeatures(mujoco_features_.get());
    log_.info("features: the MuJoCo scene's ground truth (docs/mujoco_features.md)");
    return {};
  }
  if (!f.usesBoards()) return {};
  // The cameras and the backbone run in drift-vision (or an external process); driftd only
  // creates the boards and reads the features.
  auto v = policy::BoardFeatures::create(cfg_, f, worker->vlDim());
  if (!v) return makeError(v.error());
  vision_ = std::move(v.value());
  worker->attachFeatures(vision_.get());
  log_.info(std::string("vision: ") + std::to_string(vision_->cameras().size()) +
            " camera(s), features from '" + policy::toString(f.kind) + "' (drift-vision" +
            (f.kind == policy::FeatureSourceKind::kShm ? " and an external backbone" : "") +
            "), boards " + f.observation_board + " and " + f.feature_board);
  return {};
}

Result<void> Wiring::activate() {
  if (auto r = hal_->activate(); !r) return makeError("HAL '" + hal_->name() + "': " + r.error());
  hal_active_ = true;
  if (auto r = exec_->activate(); !r) return makeError(r.error());
  if (recorder_ && cfg_.recording.autostart) {
    const record::RecorderStatus rs = recorder_->status();
    if (rs.episode == 0) {
      log_.warning("recording.autostart: no episode started: " + rs.last_error);
    } else {
      log_.info("recording: episode " + std::to_string(rs.episode) + " -> " + rs.path);
    }
  }
  log_.startDrain(ring_);
  if (sim_duration_s_ > 0.0) {
    loop_->setSimStopTick(
        static_cast<uint64_t>(std::llround(sim_duration_s_ * cfg_.rates.motorHz())));
  }
  auto rep = loop_->start(memory_locked_);
  if (!rep) return makeError(rep.error());
  rt_report_ = rep.value();
  for (const auto& w : rt_report_.warnings)
    log_.warning(w);
  // "Active" must mean "the executor is ticking on real state": wait for its first tick.
  const int64_t until = base::monotonicNs() + 5'000'000'000LL;
  // relaxed: a progress counter; the StateBoard read below has its own ordering.
  while (seg_->telemetry()->ticks.load(std::memory_order_relaxed) == 0) {
    if (base::monotonicNs() > until || !loop_->running()) {
      return makeError("executor: no tick within 5 s of starting the RT loop");
    }
    ::usleep(1000);
  }
  // A read gives up after a bounded number of torn copies; on a loaded machine the executor can
  // be preempted in the middle of its write, so retry until the same deadline.
  rt::StateSnapshot first;
  while (!rt::StateBoard(seg_->state()).read(first)) {
    if (base::monotonicNs() > until || !loop_->running()) {
      return makeError("executor: the StateBoard holds no state after the first tick");
    }
    ::usleep(1000);
  }
  if (dds_telemetry_) {
    dds_telemetry_->start(*seg_);
    const config::DdsTelemetryConfig& t = *cfg_.telemetry.dds;
    std::string topics;
    for (const std::string* n : {&t.topics.joint_states, &t.topics.joint_commands, &t.topics.status,
                                 &t.topics.diagnostics}) {
      if (!n->empty()) topics += (topics.empty() ? "" : ", ") + *n;
    }
    char rate[32];
    std::snprintf(rate, sizeof rate, "%g", t.rate_hz);
    log_.info("telemetry.dds: domain " + std::to_string(t.participant.domain_id) + ", " + rate +
              " Hz: " + topics);
  }
  // The features must flow before the worker asks for them.
  if (auto r = source_->start(); !r) return makeError(r.error());
  log_.info(std::string("lifecycle: inactive -> ") + rt::toString(exec_->lifecycle()) + " (" +
            std::to_string(cfg_.robot.joints.size()) + " joints, " +
            std::to_string(static_cast<int>(cfg_.rates.motorHz())) + " Hz motor rate, hal " +
            hal_->name() + ", source " + source_->name() + ", shm " + cfg_.queue.shm_name + ")");
  return {};
}

void Wiring::stopSources() {
  if (source_) source_->stop();
}

void Wiring::deactivateHal() {
  if (!hal_ || !hal_active_) return;
  if (auto r = hal_->deactivate(); !r) log_.error("HAL deactivate: " + r.error());
  hal_active_ = false;
  exportHalCounters(base::monotonicNs());  // the final values, for the report and driftctl
  log_.info(std::string("lifecycle: ") +
            rt::toString(exec_ ? exec_->lifecycle() : rt::Lifecycle::kInactive) +
            " -> inactive (HAL '" + hal_->name() + "' deactivated)");
}

void Wiring::exportHalCounters(int64_t now_ns) {
  for (const auto& r : hal_counters_.update(now_ns))
    log_.info(rt::HalCounterExport::describe(hal_->name(), r));
}

void Wiring::beat(int64_t now_ns) {
  if (hal_) exportHalCounters(now_ns);
  if (vision_) vision_->beat(now_ns);
}

nlohmann::ordered_json Wiring::mujocoReport() const {
  const auto* mj = dynamic_cast<const hal::MujocoHal*>(hal_.get());
  if (mj == nullptr) return nullptr;
  hal::SceneTruth t;
  nlohmann::ordered_json j;
  if (!mj->truth().read(t)) return j;
  j["sim_time_s"] = t.sim_time;
  j["ticks"] = t.ticks;
  j["success"] = t.success != 0;
  j["succeeded_during_run"] = t.succeeded != 0;
  j["first_success_s"] = t.first_success_time;
  // The current uninterrupted success (0 while the detector does not hold).
  j["success_held_s"] =
      t.success != 0 && t.success_since >= 0.0 ? t.sim_time - t.success_since : 0.0;
  j["cube_position"] = t.cube_pos;
  j["contacts"] = {{"max_active", t.max_contacts},
                   {"finger_cube_ticks", t.contact_ticks},
                   {"grasp_ticks", t.grasp_ticks},
                   {"cube_support_ticks", t.cube_table_ticks}};
  const hal::MujocoRenderStats r = mj->renderStats();
  j["render"] = {{"frames", r.frames}, {"dropped", r.dropped}, {"mean_ms", r.mean_render_ms}};
  return j;
}

double Wiring::successHeldS() const {
  const auto* mj = dynamic_cast<const hal::MujocoHal*>(hal_.get());
  hal::SceneTruth t;
  if (mj == nullptr || !mj->truth().read(t) || t.success == 0 || t.success_since < 0.0) return 0.0;
  return t.sim_time - t.success_since;
}

std::string Wiring::visionRefusal() const {
  return vision_ ? vision_->lastRefusal() : std::string();
}

}  // namespace drift::daemon
