// QoS profiles: their values, their YAML form, what Cyclone actually applies to the entities,
// and the request/offer matching they imply (on a loopback-only domain).

#include "comms/dds/qos.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <thread>

#include "comms/dds/participant.hpp"
#include "drift_msgs.h"

namespace drift::comms::dds {
namespace {

ParticipantConfig loopback(uint32_t domain) {
  setenv("CYCLONEDDS_URI", "file://" DRIFT_DDS_LOOPBACK_XML, 1);
  return ParticipantConfig{domain, DRIFT_DDS_LOOPBACK_XML};
}

TEST(Qos, ProfilesFollowTheIssue) {
  EXPECT_EQ(defaultQos(QosProfile::kCommand),
            (QosSpec{Reliability::kBestEffort, 1, Durability::kVolatile}));
  EXPECT_EQ(defaultQos(QosProfile::kState),
            (QosSpec{Reliability::kBestEffort, 1, Durability::kVolatile}));
  EXPECT_EQ(defaultQos(QosProfile::kTelemetry).reliability, Reliability::kReliable);
  EXPECT_EQ(describe(defaultQos(QosProfile::kCommand)), "best_effort, keep-last 1, volatile");
}

// The YAML form (hal.dds.qos) is parsed by config/: tests/unit/config/sections_test.cpp.

TEST(Qos, EntitiesCarryTheRequestedQos) {
  auto p = Participant::create(loopback(70));
  ASSERT_TRUE(p.ok()) << p.error();
  auto t = p.value()->topic(&drift_msg_NativeCommand_desc, "rt/qos_test");
  ASSERT_TRUE(t.ok()) << t.error();
  for (QosProfile prof : {QosProfile::kCommand, QosProfile::kState, QosProfile::kTelemetry}) {
    auto w = p.value()->writer(t.value(), defaultQos(prof));
    ASSERT_TRUE(w.ok()) << w.error();
    auto got = entityQos(w->get());
    ASSERT_TRUE(got.ok()) << got.error();
    EXPECT_EQ(got.value(), defaultQos(prof)) << describe(got.value());
    auto r = p.value()->reader(t.value(), defaultQos(prof));
    ASSERT_TRUE(r.ok()) << r.error();
    auto gr = entityQos(r->get());
    ASSERT_TRUE(gr.ok());
    EXPECT_EQ(gr.value(), defaultQos(prof));
  }
}

uint32_t matchedWriters(dds_entity_t reader) {
  dds_subscription_matched_status_t st{};
  dds_get_subscription_matched_status(reader, &st);
  return st.current_count;
}

TEST(Qos, BestEffortWriterDoesNotMatchReliableReader) {
  auto a = Participant::create(loopback(71));
  ASSERT_TRUE(a.ok()) << a.error();
  auto b = Participant::create(loopback(71));
  ASSERT_TRUE(b.ok()) << b.error();
  auto ta = a.value()->topic(&drift_msg_NativeCommand_desc, "rt/qos_match");
  auto tb = b.value()->topic(&drift_msg_NativeCommand_desc, "rt/qos_match");
  ASSERT_TRUE(ta.ok() && tb.ok());
  const QosSpec be = defaultQos(QosProfile::kCommand);
  const QosSpec rel = defaultQos(QosProfile::kTelemetry);
  auto w_be = a.value()->writer(ta.value(), be);
  auto r_rel = b.value()->reader(tb.value(), rel);
  auto r_be = b.value()->reader(tb.value(), be);
  ASSERT_TRUE(w_be.ok() && r_rel.ok() && r_be.ok());
  // The best-effort reader matching proves discovery works; only then is the reliable
  // reader's zero meaningful.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (matchedWriters(r_be->get()) == 0 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(matchedWriters(r_be->get()), 1U);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(matchedWriters(r_rel->get()), 0U);
  // A reliable writer is matched by both.
  auto w_rel = a.value()->writer(ta.value(), rel);
  ASSERT_TRUE(w_rel.ok());
  while ((matchedWriters(r_rel->get()) < 1 || matchedWriters(r_be->get()) < 2) &&
         std::chrono::steady_clock::now() < end + std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(matchedWriters(r_rel->get()), 1U);
  EXPECT_EQ(matchedWriters(r_be->get()), 2U);
}

TEST(Participant, SameDomainDifferentConfigIsRefused) {
  auto a = Participant::create(loopback(72));
  ASSERT_TRUE(a.ok()) << a.error();
  auto b = Participant::create(ParticipantConfig{72, "/tmp/other.xml"});
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("already in use"), std::string::npos) << b.error();
  auto missing = Participant::create(ParticipantConfig{73, "/nonexistent.xml"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("/nonexistent.xml"), std::string::npos);
}

}  // namespace
}  // namespace drift::comms::dds
