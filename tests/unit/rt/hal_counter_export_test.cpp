// HAL counters into the shm telemetry block: the simulated robot's counters, as another mapping
// of the segment reads them (names, kinds, values after real reads/writes); names that do not
// fit are refused and counted; a recovery counter is reported once per rise, at most once per
// period, with the rises in between folded in.
#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "hal/sim/sim_robot.hpp"
#include "rt/hal_counter_export.hpp"
#include "rt/shm_segment.hpp"
#include "rt/telemetry.hpp"
#include "tests/support/test_config.hpp"

namespace drift::rt {
namespace {

struct Segments {
  ShmSegment owner;
  ShmSegment reader;  // a second mapping, as driftctl has
};

Segments openPair(const std::string& tag) {
  SegmentSpec spec;
  spec.dims = 3;
  spec.joints = 3;
  const std::string name = test::uniqueShmName(tag);
  auto owner = ShmSegment::create(name, spec, {});
  EXPECT_TRUE(owner.ok()) << owner.error();
  auto reader = ShmSegment::open(name, false);
  EXPECT_TRUE(reader.ok()) << reader.error();
  return {std::move(owner.value()), std::move(reader.value())};
}

TEST(HalCounterExport, SimCountersReachAnotherMappingByName) {
  Segments s = openPair("halctr-sim");
  EXPECT_TRUE(readHalCounters(*s.reader.telemetry()).counters.empty());  // not attached yet
  const config::Config cfg = test::smallConfig();
  hal::SimRobot sim(cfg.robot, cfg.hal.sim, cfg.rates.motorHz());
  ASSERT_TRUE(sim.configure().ok());
  HalCounterExport ex;
  EXPECT_TRUE(ex.attach(*s.owner.telemetry(), sim).empty());
  ASSERT_TRUE(sim.activate().ok());
  hal::RobotState st;
  hal::Command cmd;
  cmd.joints = 3;
  for (int i = 0; i < 7; ++i) {
    (void)sim.read(st);
    EXPECT_EQ(sim.write(cmd), hal::HalStatus::kOk);
  }
  cmd.joints = 2;  // refused
  EXPECT_EQ(sim.write(cmd), hal::HalStatus::kError);
  sim.setFault(true);
  EXPECT_EQ(sim.read(st), hal::HalStatus::kFault);
  EXPECT_TRUE(ex.update(1).empty());
  const HalCounters h = readHalCounters(*s.reader.telemetry());
  EXPECT_EQ(h.hal, "sim");
  EXPECT_EQ(h.refused, 0U);
  EXPECT_EQ(h.updates, 1U);
  ASSERT_EQ(h.counters.size(), 6U);
  EXPECT_EQ(h.counters[0].name, "sim.reads");
  EXPECT_EQ(h.counters[0].kind, 3U);  // traffic
  EXPECT_EQ(h.get("sim.reads"), 8U);
  EXPECT_EQ(h.get("sim.writes"), 7U);
  EXPECT_EQ(h.get("sim.write_errors"), 1U);
  EXPECT_EQ(h.get("sim.fault_reads"), 1U);
  EXPECT_EQ(h.get("sim.nope", 99), 99U);
  EXPECT_EQ(halAnomalies(h, 3), "sim.write_errors 1 sim.fault_reads 1");
  EXPECT_EQ(halAnomalies(h, 1), "sim.write_errors 1 +1 more");
  // The same values in the JSON that driftctl stats --json and the report carry.
  const std::string j = toJson(snapshotTelemetry(s.reader), {});
  EXPECT_NE(j.find("\"hal_counters\":{\"hal\":\"sim\",\"refused\":0,\"updates\":1,\"counters\":{"
                   "\"sim.reads\":8,\"sim.writes\":7,\"sim.write_errors\":1,\"sim.fault_reads\":1,"
                   "\"sim.damp_writes\":0,\"sim.disabled_writes\":0}}"),
            std::string::npos)
      << j;
}

// A HAL whose counters exercise the table's limits (a test double of the contract).
class WideHal final : public hal::RobotHal {
 public:
  std::string name() const override { return "wide"; }
  hal::HalCapabilities capabilities() const override { return {}; }
  Result<void> configure() override { return {}; }
  Result<void> activate() override { return {}; }
  Result<void> deactivate() override { return {}; }
  hal::HalStatus read(hal::RobotState&) noexcept override { return hal::HalStatus::kOk; }
  hal::HalStatus write(const hal::Command&) noexcept override { return hal::HalStatus::kOk; }
  void describeCounters(hal::HalCounterList& out) const override {
    out.add("wide.recoveries", recoveries, hal::HalCounterKind::kRecovery);
    out.add("wide.temperature", temperature, hal::HalCounterKind::kGauge);
    out.add("wide.recoveries", recoveries);                               // duplicate: refused
    out.add(std::string(hal::HalCounterList::kNameMax + 1, 'x'), other);  // too long: refused
    out.add(std::string(hal::HalCounterList::kNameMax, 'y'), other);      // fits exactly
    for (uint32_t i = 0; i < kHalCounterSlots; ++i)  // 3 more than the table holds
      out.add("wide.c" + std::to_string(i), other);
  }
  std::atomic<uint64_t> recoveries{0};
  std::atomic<int16_t> temperature{-12};
  std::atomic<uint64_t> other{5};
};

TEST(HalCounterExport, RefusedNamesAndAFullTableAreCounted) {
  Segments s = openPair("halctr-wide");
  WideHal hal;
  HalCounterExport ex;
  const std::vector<std::string> refused = ex.attach(*s.owner.telemetry(), hal);
  // 2 refused by the list (duplicate, too long) + 3 that found no slot.
  ASSERT_EQ(refused.size(), 5U);
  EXPECT_EQ(refused[0], "wide.recoveries");
  EXPECT_EQ(refused[1].size(), hal::HalCounterList::kNameMax + 1);
  EXPECT_EQ(refused[4], "wide.c511");
  EXPECT_EQ(ex.exported(), kHalCounterSlots);
  (void)ex.update(1);
  const HalCounters h = readHalCounters(*s.reader.telemetry());
  EXPECT_EQ(h.refused, 5U);
  ASSERT_EQ(h.counters.size(), kHalCounterSlots);
  EXPECT_EQ(h.counters[2].name, std::string(hal::HalCounterList::kNameMax, 'y'));
  EXPECT_EQ(h.counters[kHalCounterSlots - 1].name, "wide.c508");
  EXPECT_EQ(h.get("wide.c508"), 5U);
  // A gauge is signed: two's complement in the slot, negative in the JSON.
  EXPECT_EQ(h.counters[1].kind, 1U);
  EXPECT_EQ(h.counters[1].signedValue(), -12);
  EXPECT_NE(toJson(snapshotTelemetry(s.reader), {}).find("\"wide.temperature\":-12,"),
            std::string::npos);
}

TEST(HalCounterExport, EachRecoveryIsReportedOnceAtMostOncePerPeriod) {
  Segments s = openPair("halctr-rec");
  WideHal hal;
  HalCounterExport ex;
  (void)ex.attach(*s.owner.telemetry(), hal);
  constexpr int64_t kP = HalCounterExport::kRecoveryLogPeriodNs;
  int64_t t = 1'000'000'000;
  EXPECT_TRUE(ex.update(t).empty());  // nothing recovered yet
  hal.recoveries.store(1);
  auto r = ex.update(t += 1000);
  ASSERT_EQ(r.size(), 1U);
  EXPECT_EQ(r[0].name, "wide.recoveries");
  EXPECT_EQ(r[0].value, 1U);
  EXPECT_EQ(r[0].rises, 1U);
  EXPECT_EQ(HalCounterExport::describe("wide", r[0]), "HAL 'wide' recovered (wide.recoveries = 1)");
  EXPECT_TRUE(ex.update(t += 1000).empty());  // logged once, not again
  hal.recoveries.store(3);                    // two more within the period: held back
  EXPECT_TRUE(ex.update(t += kP / 2).empty());
  EXPECT_EQ(readHalCounters(*s.reader.telemetry()).get("wide.recoveries"), 3U);  // value is live
  r = ex.update(t += kP);
  ASSERT_EQ(r.size(), 1U);
  EXPECT_EQ(r[0].value, 3U);
  EXPECT_EQ(r[0].rises, 2U);
  EXPECT_EQ(HalCounterExport::describe("wide", r[0]),
            "HAL 'wide' recovered (wide.recoveries = 3, 2 recoveries since the last line)");
  EXPECT_TRUE(ex.update(t += kP).empty());
}

}  // namespace
}  // namespace drift::rt
