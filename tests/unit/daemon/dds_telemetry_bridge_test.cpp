// DdsTelemetryBridge on a shm segment written by the test as the executor would (counters,
// lifecycle): its thread publishes what the block holds, stop() sends the last state and
// joins. A Cyclone reader in the same process on loopback receives the DiagnosticArray.
#include "daemon/dds_telemetry_bridge.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <string>
#include <thread>

#include "comms/dds/participant.hpp"
#include "comms/dds/qos.hpp"
#include "ros2_msgs.h"
#include "rt/shm_layout.hpp"
#include "tests/support/test_config.hpp"

namespace drift::daemon {
namespace {

constexpr uint32_t kDomain = 166;

config::Config telemetryConfig() {
  auto r = config::parseConfig(
      test::smallConfigYaml() + "telemetry:\n  dds:\n    domain_id: " + std::to_string(kDomain) +
          "\n    cyclonedds_config: " DRIFT_DDS_LOOPBACK_XML "\n    rate_hz: 200\n",
      "t.yaml");
  EXPECT_TRUE(r.ok()) << r.error();
  return r.value();
}

// The executor entry's key/values of the next DiagnosticArray whose `key` equals `want`.
bool waitForValue(dds_entity_t reader, const std::string& key, const std::string& want,
                  std::map<std::string, std::string>* kv, int* level) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < end) {
    void* buf[1] = {nullptr};
    dds_sample_info_t info;
    bool found = false;
    while (!found && dds_take(reader, buf, &info, 1, 1) > 0) {
      if (info.valid_data) {
        const auto* a = static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(buf[0]);
        if (a->status._length > 0) {
          const auto& e = a->status._buffer[0];
          kv->clear();
          for (uint32_t k = 0; k < e.values._length; ++k)
            (*kv)[e.values._buffer[k].key] = e.values._buffer[k].value;
          *level = e.level;
          found = kv->count(key) != 0 && kv->at(key) == want;
        }
      }
      dds_return_loan(reader, buf, 1);
    }
    if (found) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(DdsTelemetryBridge, PublishesTheShmBlockAndTheLastStateAtStop) {
  const config::Config cfg = telemetryConfig();
  auto seg = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg));
  ASSERT_TRUE(seg.ok()) << seg.error();
  auto sub = comms::dds::Participant::create(cfg.telemetry.dds->participant);
  ASSERT_TRUE(sub.ok()) << sub.error();
  auto topic =
      sub.value()->topic(&diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics");
  ASSERT_TRUE(topic.ok()) << topic.error();
  auto reader = sub.value()->reader(topic.value(),
                                    comms::dds::defaultQos(comms::dds::QosProfile::kTelemetry));
  ASSERT_TRUE(reader.ok()) << reader.error();

  LogSink log;
  auto bridge = DdsTelemetryBridge::create(cfg, "sim", log);
  ASSERT_TRUE(bridge.ok()) << bridge.error();
  ASSERT_NE(bridge.value(), nullptr);
  rt::TelemetryBlock* t = seg->telemetry();
  // relaxed: the test is the only writer; the bridge reads through snapshotTelemetry.
  t->lifecycle.store(static_cast<uint32_t>(rt::Lifecycle::kActive), std::memory_order_relaxed);
  t->ticks.store(100, std::memory_order_relaxed);
  t->overruns.store(7, std::memory_order_relaxed);
  bridge.value()->start(*seg);

  std::map<std::string, std::string> kv;
  int level = -1;
  ASSERT_TRUE(waitForValue(reader->get(), "overruns", "7", &kv, &level));
  EXPECT_EQ(kv.at("lifecycle"), "active");
  EXPECT_EQ(kv.at("ticks"), "100");
  // The executor moves on while the thread runs: the next samples carry the new counts.
  t->ticks.store(5000, std::memory_order_relaxed);
  t->overruns.store(9, std::memory_order_relaxed);
  ASSERT_TRUE(waitForValue(reader->get(), "ticks", "5000", &kv, &level));
  EXPECT_EQ(kv.at("overruns"), "9");
  // The daemon stops: the last sample is the state it stopped in.
  t->lifecycle.store(static_cast<uint32_t>(rt::Lifecycle::kInactive), std::memory_order_relaxed);
  bridge.value()->stop();
  ASSERT_TRUE(waitForValue(reader->get(), "lifecycle", "inactive", &kv, &level));
  EXPECT_EQ(level, 1) << "inactive is WARN";
  const TelemetryThreadStats st = bridge.value()->stats();
  EXPECT_GE(st.published, 3U);
  EXPECT_EQ(st.errors, 0U);
  bridge.value()->stop();  // idempotent
  EXPECT_EQ(bridge.value()->stats().published, st.published);
}

TEST(DdsTelemetryBridge, NoSectionNoBridge) {
  auto cfg = config::parseConfig(test::smallConfigYaml(), "t.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  LogSink log;
  auto bridge = DdsTelemetryBridge::create(cfg.value(), "sim", log);
  ASSERT_TRUE(bridge.ok()) << bridge.error();
  EXPECT_EQ(bridge.value(), nullptr);
}

}  // namespace
}  // namespace drift::daemon
