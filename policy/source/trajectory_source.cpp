#include "policy/source/trajectory_source.hpp"

#include <unistd.h>

#include <cmath>

namespace drift::policy {

Result<Trajectory> loadConfiguredTrajectory(const config::Config& cfg) {
  const auto& tc = cfg.policy.trajectory;
  const std::string path = cfg.resolvePath(tc.file);
  auto traj = Trajectory::load(path, cfg.robot);
  if (!traj) return makeError(traj.error());
  if (tc.loop) {
    const auto& w = traj->waypoints();
    for (size_t j = 0; j < w.front().q.size(); ++j) {
      if (std::abs(w.front().q[j] - w.back().q[j]) > 1e-9) {
        return makeError("trajectory '" + path +
                         "': policy.trajectory.loop is true but the last waypoint differs from "
                         "the first (joint '" +
                         cfg.robot.joints[j].name + "')");
      }
    }
  }
  return traj;
}

Result<std::unique_ptr<TrajectorySource>> TrajectorySource::create(const config::Config& cfg,
                                                                   rt::ShmSegment& seg) {
  const auto& tc = cfg.policy.trajectory;
  auto traj = loadConfiguredTrajectory(cfg);
  if (!traj) return makeError(traj.error());
  if (tc.republish_rows >= seg.horizon()) {
    return makeError(cfg.file + ": policy.trajectory.republish_rows must be below the horizon (" +
                     std::to_string(seg.horizon()) + ")");
  }
  auto w = rt::ChunkWriter::attach(seg);
  if (!w) return makeError(w.error());
  return std::unique_ptr<TrajectorySource>(
      new TrajectorySource(cfg, seg, std::move(w.value()), std::move(traj.value())));
}

TrajectorySource::TrajectorySource(const config::Config& cfg, rt::ShmSegment& seg,
                                   rt::ChunkWriter w, Trajectory t)
    : cfg_(cfg),
      seg_(seg),
      writer_(std::move(w)),
      traj_(std::move(t)),
      board_(seg.state()),
      h_(seg.horizon()),
      d_(seg.dims()),
      republish_rows_(cfg.policy.trajectory.republish_rows != 0
                          ? cfg.policy.trajectory.republish_rows
                          : seg.horizon() / 2),
      q_start_(seg.dims(), 0.0),
      rows_(static_cast<size_t>(seg.horizon()) * seg.dims()) {}

TrajectorySource::~TrajectorySource() {
  stop();
}

Result<void> TrajectorySource::start() {
  if (thread_.joinable()) return makeError("trajectory source already started");
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  return {};
}

void TrajectorySource::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void TrajectorySource::addToReport(nlohmann::ordered_json& driftd) const {
  driftd["trajectory_chunks_published"] = published();
  driftd["trajectory_chunks_rejected"] = rejected();
}

void TrajectorySource::run() {
  pthread_setname_np(pthread_self(), "drift-traj");
  // Wake four times per action step: late enough to be cheap, early enough to never underrun.
  const auto sleep_us = static_cast<useconds_t>(std::max(250.0, 0.25e6 / cfg_.rates.action_hz));
  while (!stop_.load(std::memory_order_acquire)) {
    stepOnce();
    writer_.heartbeat();
    usleep(sleep_us);
  }
}

void TrajectorySource::plannedAt(int64_t k, double* q) const {
  const double t = static_cast<double>(k - k_origin_) / cfg_.rates.action_hz;
  const double approach = cfg_.policy.trajectory.approach_time_s;
  if (t < approach) {
    std::vector<double> target(d_);
    traj_.sample(0.0, false, target.data());
    const double s = minJerk(t / approach);
    for (uint32_t j = 0; j < d_; ++j)
      q[j] = q_start_[j] + s * (target[j] - q_start_[j]);
    return;
  }
  traj_.sample(t - approach, cfg_.policy.trajectory.loop, q);
}

bool TrajectorySource::stepOnce() {
  rt::StateSnapshot snap;
  if (!board_.read(snap)) return false;  // executor not running yet
  const uint64_t epoch = writer_.currentEpoch();
  const int64_t k = writer_.currentStep();
  if (!have_origin_ || epoch != epoch_) {
    // (Re)start from the measured state: after a reset the robot may be anywhere.
    for (uint32_t j = 0; j < d_; ++j)
      q_start_[j] = snap.state.position[j];
    k_origin_ = k;
    epoch_ = epoch;
    have_origin_ = true;
    have_chunk_ = false;
  }
  if (have_chunk_ && k < last_start_ + static_cast<int64_t>(h_ - republish_rows_)) return false;
  std::vector<double> q(d_);
  for (uint32_t i = 0; i < h_; ++i) {
    plannedAt(k + i, q.data());
    for (uint32_t j = 0; j < d_; ++j)
      rows_[static_cast<size_t>(i) * d_ + j] = static_cast<float>(q[j]);
  }
  if (!publishPlannedChunk(writer_, rows_, h_, k, epoch, published_, rejected_)) return false;
  last_start_ = k;
  have_chunk_ = true;
  return true;
}

}  // namespace drift::policy
