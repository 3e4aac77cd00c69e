#pragma once
// ExternalSource (policy.source: external): nothing in driftd writes the queue; another process
// takes the writer lease and publishes (docs/queue.md). This object makes that mode explicit:
// it remembers the lease state when driftd starts and reports what the external writer did
// (lease holder, leases taken, heartbeats, chunks published and adopted) from the queue header
// and the telemetry block.
//
// Thread contract: every member from the owner (daemon) thread; no thread of its own.

#include "policy/source/chunk_source.hpp"

namespace drift::policy {

class ExternalSource final : public ChunkSource {
 public:
  explicit ExternalSource(const rt::ShmSegment& seg) : seg_(seg) {}
  const char* name() const override { return "external"; }
  Result<void> start() override;
  void stop() override {}
  void addToReport(nlohmann::ordered_json& driftd) const override;

 private:
  const rt::ShmSegment& seg_;
  uint64_t leases_at_start_ = 0;
  uint64_t seq_at_start_ = 0;
};

}  // namespace drift::policy
