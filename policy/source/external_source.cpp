#include "policy/source/external_source.hpp"

#include "rt/telemetry.hpp"

namespace drift::policy {

Result<void> ExternalSource::start() {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg_);
  leases_at_start_ = s.lease_count;
  // relaxed: a counter read for the report; no data is read through it.
  seq_at_start_ = seg_.header()->writer_seq.load(std::memory_order_relaxed);
  return {};
}

void ExternalSource::addToReport(nlohmann::ordered_json& driftd) const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg_);
  nlohmann::ordered_json o;
  // 0: no process holds the lease now (the writer released it, or none ever came).
  // writer_pid is left behind when a writer releases (docs/queue.md): only a held token names a
  // holder.
  o["lease_holder_pid"] = s.lease_token != 0 ? s.writer_pid : 0;
  o["leases_taken"] = s.lease_count - leases_at_start_;
  o["lease_token"] = s.lease_token;  // 0: no lease; changes whenever the lease changes hands
  // -1: never stamped; compare with lease_timeout_ns (docs/queue.md).
  o["writer_heartbeat_age_ns"] = s.writer_heartbeat_age_ns;
  // Sequence numbers handed out since start: every writer (C++ ChunkWriter, tools/drift_shm.py)
  // takes one per publish, while the telemetry's chunks_published counts C++ writers only.
  // relaxed: as in start().
  o["writer_chunks_published"] =
      seg_.header()->writer_seq.load(std::memory_order_relaxed) - seq_at_start_;
  o["writer_chunks_adopted"] = s.adopted;
  uint64_t rejected = 0;
  for (uint64_t r : s.publish_rejected)
    rejected += r;
  o["writer_publish_rejected"] = rejected;  // refused at publish by the queue (C++ writers)
  driftd["external"] = std::move(o);
}

}  // namespace drift::policy
