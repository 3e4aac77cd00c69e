// ChunkSource: the factory maps policy.source to its object, and the external-writer source
// reports what another writer did on the queue (lease, sequence numbers, refusals).
#include "policy/source/chunk_source.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <optional>
#include <vector>

#include "policy/source/external_source.hpp"
#include "rt/chunk_queue.hpp"

namespace drift::policy {
namespace {

class ExternalSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rt::SegmentSpec spec;
    spec.horizon = 8;
    spec.dims = 2;
    spec.joints = 2;
    spec.capacity = 4;
    auto s = rt::ShmSegment::createAnonymous(spec);
    ASSERT_TRUE(s.ok()) << s.error();
    seg_.emplace(std::move(s.value()));
  }
  rt::PublishResult publish(rt::ChunkWriter& w, float value, int64_t start) {
    std::vector<float> rows(4 * 2, value);
    rt::ChunkMeta m;
    m.start_step = start;
    m.obs_step = 0;
    return w.publish(m, rows, 4, {});
  }
  nlohmann::ordered_json report(const ChunkSource& src) {
    nlohmann::ordered_json d;
    src.addToReport(d);
    return d;
  }
  std::optional<rt::ShmSegment> seg_;
};

TEST_F(ExternalSourceTest, ReportsOnlyWhatTheWriterDidAfterStart) {
  {
    // A writer before driftd's start (a previous run of the policy server): not counted.
    auto early = rt::ChunkWriter::attach(*seg_);
    ASSERT_TRUE(early.ok()) << early.error();
    ASSERT_TRUE(publish(early.value(), 0.1f, 5).ok());
  }
  ExternalSource src(*seg_);
  EXPECT_STREQ(src.name(), "external");
  ASSERT_TRUE(src.start().ok());
  {
    auto w = rt::ChunkWriter::attach(*seg_);
    ASSERT_TRUE(w.ok()) << w.error();
    ASSERT_TRUE(publish(w.value(), 0.2f, 10).ok());
    ASSERT_TRUE(publish(w.value(), 0.3f, 12).ok());
    EXPECT_FALSE(publish(w.value(), std::nanf(""), 14).ok());  // refused by the queue
    const auto live = report(src)["external"];
    EXPECT_EQ(live["lease_holder_pid"].get<uint64_t>(), static_cast<uint64_t>(::getpid()));
    EXPECT_EQ(live["leases_taken"].get<uint64_t>(), 1U);
    EXPECT_EQ(live["writer_chunks_published"].get<uint64_t>(), 2U);
    EXPECT_EQ(live["writer_publish_rejected"].get<uint64_t>(), 1U);
  }
  const auto after = report(src)["external"];
  EXPECT_EQ(after["lease_holder_pid"].get<uint64_t>(), 0U);  // the writer released the lease
  EXPECT_EQ(after["writer_chunks_published"].get<uint64_t>(), 2U);
  EXPECT_EQ(after["writer_chunks_adopted"].get<uint64_t>(), 0U);  // no executor here
}

TEST_F(ExternalSourceTest, FactoryPicksTheSourceByPolicySource) {
  config::Config cfg;
  cfg.file = "x.yaml";
  cfg.policy.source = "external";
  auto src = makeChunkSource(cfg, *seg_);
  ASSERT_TRUE(src.ok()) << src.error();
  EXPECT_STREQ(src.value()->name(), "external");
  EXPECT_NE(dynamic_cast<ExternalSource*>(src.value().get()), nullptr);
  cfg.policy.source = "telepathy";
  auto bad = makeChunkSource(cfg, *seg_);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("x.yaml: policy.source: unknown source 'telepathy'"),
            std::string::npos)
      << bad.error();
}

}  // namespace
}  // namespace drift::policy
