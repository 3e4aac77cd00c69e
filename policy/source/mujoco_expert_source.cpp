#include "policy/source/mujoco_expert_source.hpp"

#include <pthread.h>
#include <unistd.h>

#include <algorithm>

namespace drift::policy {

Result<std::unique_ptr<MujocoExpertSource>> MujocoExpertSource::create(const config::Config& cfg,
                                                                       rt::ShmSegment& seg) {
  if (!cfg.hal.mujoco) {
    return makeError(cfg.file + ": policy.source mujoco_expert needs a hal.mujoco section");
  }
  auto e = hal::PickPlaceExpert::create(cfg.hal.mujoco->model, cfg.robot);
  if (!e) return makeError(e.error());
  auto w = rt::ChunkWriter::attach(seg);
  if (!w) return makeError(w.error());
  return std::unique_ptr<MujocoExpertSource>(
      new MujocoExpertSource(cfg, seg, std::move(w.value()), std::move(e.value())));
}

MujocoExpertSource::MujocoExpertSource(const config::Config& cfg, rt::ShmSegment& seg,
                                       rt::ChunkWriter w, std::unique_ptr<hal::PickPlaceExpert> e)
    : cfg_(cfg),
      writer_(std::move(w)),
      expert_(std::move(e)),
      board_(seg.state()),
      h_(seg.horizon()),
      d_(seg.dims()),
      republish_rows_(cfg.policy.mujoco_expert.republish_rows != 0
                          ? cfg.policy.mujoco_expert.republish_rows
                          : seg.horizon() / 2),
      rows_(static_cast<size_t>(seg.horizon()) * seg.dims()),
      q_(seg.dims()) {}

MujocoExpertSource::~MujocoExpertSource() {
  stop();
}

Result<void> MujocoExpertSource::start() {
  if (truth_ == nullptr) {
    return makeError("mujoco_expert: no ground truth attached (hal.type must be mujoco)");
  }
  if (thread_.joinable()) return makeError("mujoco_expert source already started");
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  return {};
}

void MujocoExpertSource::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void MujocoExpertSource::addToReport(nlohmann::ordered_json& driftd) const {
  nlohmann::ordered_json e;
  // relaxed: counters.
  e["plans"] = plans_.load(std::memory_order_relaxed);
  e["chunks_published"] = published_.load(std::memory_order_relaxed);
  e["chunks_rejected"] = rejected_.load(std::memory_order_relaxed);
  // acquire: pairs with the release after plan_error_ was written.
  e["plan_error"] = plan_failed_.load(std::memory_order_acquire) ? plan_error_ : std::string();
  driftd["mujoco_expert"] = e;
}

void MujocoExpertSource::run() {
  pthread_setname_np(pthread_self(), "drift-expert");
  // Four wake-ups per action step of simulated time (faster under --sim-speed).
  const double step_s = 1.0 / (cfg_.rates.action_hz * cfg_.rates.sim_speed);
  const auto sleep_us = static_cast<useconds_t>(std::max(100.0, 0.25e6 * step_s));
  while (!stop_.load(std::memory_order_acquire)) {
    stepOnce();
    writer_.heartbeat();
    usleep(sleep_us);
  }
}

bool MujocoExpertSource::stepOnce() {
  rt::StateSnapshot snap;
  if (!board_.read(snap) || truth_ == nullptr) return false;
  const uint64_t epoch = writer_.currentEpoch();
  const int64_t k = writer_.currentStep();
  if (!have_origin_ || epoch != epoch_) {
    // (Re)plan from the scene as it is now: after a reset the cube may be anywhere.
    hal::SceneTruth t;
    if (!truth_->read(t)) return false;
    have_origin_ = true;
    epoch_ = epoch;
    k_origin_ = k;
    have_chunk_ = false;
    plan_.clear();
    plans_.fetch_add(1, std::memory_order_relaxed);
    auto plan = expert_->plan(t, cfg_.policy.mujoco_expert.speed);
    if (!plan) {
      plan_error_ = plan.error();
      // release: plan_error_ is written.
      plan_failed_.store(true, std::memory_order_release);
      return false;
    }
    plan_ = std::move(plan.value());
  }
  if (plan_.empty()) return false;
  if (have_chunk_ && k < last_start_ + static_cast<int64_t>(h_ - republish_rows_)) return false;
  for (uint32_t i = 0; i < h_; ++i) {
    const double t = static_cast<double>(k + i - k_origin_) / cfg_.rates.action_hz;
    hal::sampleExpertPlan(plan_, t, q_.data());
    for (uint32_t j = 0; j < d_; ++j)
      rows_[static_cast<size_t>(i) * d_ + j] = static_cast<float>(q_[j]);
  }
  if (!publishPlannedChunk(writer_, rows_, h_, k, epoch, published_, rejected_)) return false;
  last_start_ = k;
  have_chunk_ = true;
  return true;
}

}  // namespace drift::policy
