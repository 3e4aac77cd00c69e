#include "policy/source/external_source.hpp"

#include "rt/telemetry.hpp"

namespace drift::policy {

Result<void> ExternalSource::start() {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg_);
  leases_at_start_ = s.lease_count;
  heartbeats_at_start_ = s.writer_heartbeat;
  return {};
}

void ExternalSource::addToReport(nlohmann::ordered_json& driftd) const {
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg_);
  nlohmann::ordered_json o;
  // 0: no process holds the lease now (the writer released it, or none ever came).
  o["lease_holder_pid"] = s.writer_pid;
  o["leases_taken"] = s.lease_count - leases_at_start_;
  o["writer_heartbeats"] = s.writer_heartbeat - heartbeats_at_start_;
  o["chunks_published"] = s.published;
  o["chunks_adopted"] = s.adopted;
  uint64_t rejected = 0;
  for (uint64_t r : s.publish_rejected)
    rejected += r;
  o["publish_rejected"] = rejected;
  driftd["external"] = std::move(o);
}

}  // namespace drift::policy
