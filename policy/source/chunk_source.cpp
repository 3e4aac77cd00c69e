#include "policy/source/chunk_source.hpp"

#include "policy/source/external_source.hpp"
#include "policy/source/mujoco_expert_source.hpp"
#include "policy/source/trajectory_source.hpp"
#include "policy/worker/inference_worker.hpp"

namespace drift::policy {

template <typename T>
static Result<std::unique_ptr<ChunkSource>> upcast(Result<std::unique_ptr<T>> r) {
  if (!r) return makeError(r.error());
  return std::unique_ptr<ChunkSource>(std::move(r.value()));
}

bool publishPlannedChunk(rt::ChunkWriter& writer, std::span<const float> rows, uint32_t h,
                         int64_t k, uint64_t epoch, std::atomic<uint64_t>& published,
                         std::atomic<uint64_t>& rejected) {
  rt::ChunkMeta meta;
  meta.start_step = k;
  meta.obs_step = k;
  meta.epoch = epoch;
  meta.source = 1;
  const rt::PublishResult r = writer.publish(meta, rows, h, {});
  if (!r.ok()) {
    rejected.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
    return false;
  }
  published.fetch_add(1, std::memory_order_relaxed);  // relaxed: statistic
  return true;
}

Result<std::unique_ptr<ChunkSource>> makeChunkSource(const config::Config& cfg,
                                                     rt::ShmSegment& seg) {
  // The one place that maps policy.source to a type; config validation already limited the
  // value to these four.
  const std::string& s = cfg.policy.source;
  if (s == "trajectory") return upcast(TrajectorySource::create(cfg, seg));
  if (s == "builtin") return upcast(InferenceWorker::create(cfg, seg));
  if (s == "mujoco_expert") return upcast(MujocoExpertSource::create(cfg, seg));
  if (s == "external") return std::unique_ptr<ChunkSource>(std::make_unique<ExternalSource>(seg));
  return makeError(cfg.file + ": policy.source: unknown source '" + s +
                   "' (trajectory, builtin, external or mujoco_expert)");
}

}  // namespace drift::policy
